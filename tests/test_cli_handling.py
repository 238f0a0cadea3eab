"""``cablerobot handling``: files on a short run, refusals with exit code 2 and one line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cablerobot.cli.main import main
from cablerobot.studies.handling_io import load_trace_npz


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    errors = [e for e in err if e.startswith("cablerobot: error:")]
    assert len(errors) == 1, err
    assert "Traceback" not in "\n".join(err)
    return errors[0]


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("handling") / "out"
    code = main(["handling", "--duration", "0.6", "--no-progress", "--csv-rate", "50", "--out", str(out)])
    return code, out


def test_handling_writes_figure_logs_summary(short_run):
    code, out = short_run
    assert code == 0
    for name in ("handling.png", "summary.json", "handling_std.npz", "handling_apc.npz", "handling_std.csv",
                 "handling_apc.csv"):
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["controllers"]) == {"std", "apc"}
    apc = summary["controllers"]["apc"]
    assert apc["duration_s"] > 0.5 and len(apc["forces"]["share_below_f_min"]) == 8
    assert apc["force_tracking"]["rms_N"] is not None
    assert summary["controllers"]["std"]["force_tracking"]["rms_N"] is None
    assert apc["step_time"]["steps"] == 600
    # the log round-trips and holds the figures of the summary
    tr = load_trace_npz(out / "handling_apc.npz")
    assert tr.forces_target is not None and tr.feasible is not None
    assert np.min(tr.forces_measured) == pytest.approx(apc["forces"]["min_N"])
    header = (out / "handling_std.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["t", "x_tar"] and "f8_meas" in header and "f1_tar" not in header


def test_refuses_non_empty_out_without_force(short_run, capsys):
    _, out = short_run
    assert main(["handling", "--duration", "0.1", "--no-progress", "--out", str(out)]) == 2
    assert "not empty" in _one_line_error(capsys)


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        ('format = "cablerobot-handling/1"\nbogus_key = 1\n', "bogus_key"),
        ('format = "cablerobot-handling/1"\n[object]\nmass = -3.0\n', "object.mass"),
        ('format = "cablerobot-handling/1"\n[[eta]]\ntime = 0.0\nvalue = 1.5\n', "eta"),
        ("not toml [[[", "scenario"),
    ],
)
def test_rejects_bad_scenario_file(tmp_path, capsys, content, fragment):
    bad = tmp_path / "bad.toml"
    bad.write_text(content)
    out = tmp_path / "out"
    assert main(["handling", "--scenario", str(bad), "--duration", "0.1", "--out", str(out)]) == 2
    assert fragment in _one_line_error(capsys)
    assert not out.exists()  # nothing written before the scenario is valid


def test_rejects_missing_scenario_and_bad_duration(tmp_path, capsys):
    assert main(["handling", "--scenario", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "no such file" in _one_line_error(capsys)
    assert main(["handling", "--duration", "-1", "--out", str(tmp_path / "o")]) == 2
    assert "--duration" in _one_line_error(capsys)


def test_rejects_negative_seed_before_writing(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["handling", "--seed", "-1", "--duration", "0.1", "--no-progress", "--out", str(out)]) == 2
    assert "--seed must be an integer >= 0, got -1" in _one_line_error(capsys)
    assert not out.exists()
    assert main(["reproduce", "--quick", "--seed", "-3", "--no-progress", "--out", str(out)]) == 2
    assert "--seed must be an integer >= 0, got -3" in _one_line_error(capsys)
    assert not out.exists()


def test_bundled_scenario_by_name(tmp_path, capsys):
    out = tmp_path / "short"
    rc = main(["handling", "--scenario", "handling_short", "--controller", "apc", "--duration", "0.3",
               "--no-progress", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    assert "handling_short" in (out / "summary.json").read_text()
    rc = main(["handling", "--scenario", "no_such_scenario", "--no-progress", "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert rc == 2 and "bundled scenario (handling_default, handling_short)" in err
    assert not (tmp_path / "x").exists()
