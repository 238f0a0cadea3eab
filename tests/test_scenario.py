"""Scenario files: the bundled default and rejected bad files."""

import tomllib
from importlib import resources

import pytest

from cablerobot.errors import ScenarioError
from cablerobot.simulation import load_scenario, scenario_from_dict


def _default():
    text = resources.files("cablerobot.data").joinpath("handling_default.toml").read_text()
    return tomllib.loads(text)


def test_default_loads():
    sc = load_scenario()
    assert sc.object.mass == 15.2
    assert sc.object.load_time == 22.0 and sc.object.unload_time == 55.4
    assert sc.total_duration() == 80.0
    tr = sc.build_trajectory()
    assert tr.at_rest(22.0, 23.0) and tr.at_rest(55.4, 56.4)


@pytest.mark.parametrize(
    ("change", "path"),
    [
        (lambda d: d.update(bogus=1), "bogus"),
        (lambda d: d["object"].update(colour="red"), "object.colour"),
        (lambda d: d["object"].update(mass=-1.0), "object.mass"),
        (lambda d: d["eta"][1].update(value=1.5), "eta[1].value"),
        (lambda d: d["eta"][2].update(time=1.0), "eta[2].time"),
        (lambda d: d["object"].update(unload_time=10.0), "object.unload_time"),
        (lambda d: d["object"].update(load_time=19.0), "object.load_time"),
        (lambda d: d["trajectory"]["waypoints"][2].update(dwell=-1.0), "trajectory.waypoints[2].dwell"),
        (
            lambda d: d["plant"]["mismatch"].update(drum_radius_rel_std=-0.1),
            "plant.mismatch.drum_radius_rel_std",
        ),
    ],
)
def test_bad_files_name_the_field(change, path):
    d = _default()
    change(d)
    with pytest.raises(ScenarioError, match=path.replace("[", r"\[").replace("]", r"\]")):
        scenario_from_dict(d, "test.toml")


def test_unreadable(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("x = [")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(bad)
