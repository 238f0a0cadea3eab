"""The handling task on a user's own robot (issue 19): generated from the robot, checked before it
runs, the controller and plant derived from the robot, one line where no task can be derived."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from tests.community_data import CASPR_DIR, WIREX_DIR

import cablerobot as cr
from cablerobot.analysis.workspace_grid import default_bounds
from cablerobot.cli.main import main
from cablerobot.errors import ScenarioError
from cablerobot.model.plausibility import design_warnings
from cablerobot.simulation import load_scenario, run_handling
from cablerobot.simulation.precheck import check_plan
from cablerobot.simulation.robot_scenario import complete_scenario, scenario_for_robot, scenario_toml
from cablerobot.studies.faults import DEFAULT_FAULTS, default_faults

DATA = Path(__file__).resolve().parent / "data"
#: spatial community robots (and box8) whose handling task is generated, with why a robot is refused
GENERATED = {
    "copacabana": "copacabana",
    "COPacabana_Handling_2016": str(WIREX_DIR / "COPacabana_Handling_2016.wcrfx"),
    "IPAnema2": str(WIREX_DIR / "IPAnema2.wcrfx"),
    "ACROBOT": str(CASPR_DIR / "ACROBOT"),
    "CAROCA": str(CASPR_DIR / "CAROCA"),
    "Example_spatial": str(CASPR_DIR / "Example_spatial"),
    "IPAnema_1": str(CASPR_DIR / "IPAnema_1"),
    "IPAnema_2": str(CASPR_DIR / "IPAnema_2"),
    "MACARM_caspr": str(CASPR_DIR / "MACARM"),
    "The_Cable_Robot_Simulator": str(CASPR_DIR / "The_Cable_Robot_Simulator"),
    "FAST": str(CASPR_DIR / "FAST"),  # m = n: STD only (CASPR has no drive data: drives sized to f_max)
}
REFUSED = {  # robot -> a fragment of the one-line reason
    "CoGiRo": (str(WIREX_DIR / "CoGiRo.wcrfx"), "drives cannot pull"),
    "ExpoLeft": (str(WIREX_DIR / "ExpoLeft.wcrfx"), "drives cannot pull"),
    "IPAnema_wirex": (str(WIREX_DIR / "IPAnema.wcrfx"), "drives cannot pull"),
    "CableMasterRobot": (str(WIREX_DIR / "CableMasterRobot.wcrfx"), "hold the platform"),
    "MACARM_wirex": (str(WIREX_DIR / "MACARM.wcrfx"), "cannot hold an object"),
    "NIST_ROBOCRANE": (str(CASPR_DIR / "NIST_ROBOCRANE"), "hold the platform"),
    "planar4": ("planar4", "needs a spatial robot"),
}
#: robots whose file gives an implausibly large inertia (design_warnings names it): CASPR's IPAnema_1 puts
#: 14 kg m^2 on a 25 kg platform with anchors 0.085 m from its centre (a radius of gyration of 0.75 m), a
#: slow tilt on short lever arms that both controllers excite; checked with the file's inertia (APC far
#: better than STD) and with a plausible one (the 99 % criterion)
IMPLAUSIBLE_INERTIA = {"IPAnema_1"}


def _robot(src: str) -> cr.Robot:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return cr.load_robot(src)


@pytest.mark.parametrize("name", sorted(GENERATED))
def test_generated_task_is_valid_and_checked(name):
    robot = _robot(GENERATED[name])
    sc, notes = scenario_for_robot(robot)
    assert [n.split(":")[0] for n in notes][:5] == ["poses", "object", "timing", "eta", "plant"]
    o = sc.object
    assert o is not None and 0.0 < o.mass <= 1.1 * robot.platform_mass + 1e-9
    traj = sc.build_trajectory()
    assert traj.at_rest(o.load_time, o.load_time + o.load_ramp)  # loading and unloading at rest
    assert traj.at_rest(o.unload_time, o.unload_time + o.unload_ramp)
    kind = "apc" if robot.m > robot.n else "std"
    assert check_plan(robot, sc, kind, every=5).ok  # no pose the cables cannot hold
    # the poses lie inside the workspace box (the frame box; below the anchors for a suspended robot)
    box = default_bounds(robot, 1500)
    lo, hi = np.array([b[0] for b in box]), np.array([b[1] for b in box])
    for w in sc.trajectory.waypoints:
        assert np.all(np.asarray(w.position) >= lo - 1e-9) and np.all(np.asarray(w.position) <= hi + 1e-9)


@pytest.mark.parametrize("name", sorted(REFUSED))
def test_a_robot_without_a_task_gets_one_line(name, tmp_path, capsys):
    src, why = REFUSED[name]
    with pytest.raises(ScenarioError, match=why) as exc:
        scenario_for_robot(_robot(src))
    assert "\n" not in str(exc.value)
    out = tmp_path / "h"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["handling", src, "--no-progress", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("cablerobot: error: ") and why in err[-1]
    assert not out.exists()  # checked before --out was touched


def _inside_share(log, jam: tuple[float, float], band: float = 10.0) -> float:
    keep = ~((log.t >= jam[0]) & (log.t <= jam[1] + 0.5))
    f = log.forces_measured[keep]
    inside = np.all((f >= log.f_min - band) & (f <= log.f_max + band), axis=1)
    return float(inside.mean())


def _closed_loop(robot: cr.Robot) -> tuple[dict[str, float], dict[str, float]]:
    """Both controllers (STD only for m = n) on the robot's generated task: the share of cycles with every
    measured force inside the limits (beyond the sensor band) outside the jam, and the largest position
    error (true pose), per controller."""
    sc, _ = scenario_for_robot(robot)
    jam = (sc.jam_start(), sc.jam_start() + sc.object.jam_duration)
    logs = {c: run_handling(robot, sc, c) for c in (("std", "apc") if robot.m > robot.n else ("std",))}
    for log in logs.values():
        assert np.all(np.isfinite(log.true_pose)) and np.all(np.isfinite(log.forces_true))
    share = {c: _inside_share(lg, jam) for c, lg in logs.items()}
    err = {c: float(np.max(np.linalg.norm(lg.true_pose[:, :3] - lg.target_pose[:, :3], axis=1)))
           for c, lg in logs.items()}  # fmt: skip
    return share, err


@pytest.mark.parametrize("name", sorted(GENERATED))
def test_generated_task_in_closed_loop(name):
    """Both controllers on the generated task: APC's measured forces inside [f_min, f_max] (beyond the
    sensor band) outside the jam in at least 99 % of cycles, its pose error within 1.5 x STD's."""
    robot = _robot(GENERATED[name])
    share, err = _closed_loop(robot)
    if "apc" not in share:
        return
    if name in IMPLAUSIBLE_INERTIA:
        assert any("platform.inertia: largest principal moment" in w for w in design_warnings(robot))
        assert 1.0 - share["apc"] < 0.5 * (1.0 - share["std"]), share  # APC damps what STD lets swing
        b = robot.platform_anchors - robot.platform_anchors.mean(axis=0)
        plausible = 0.3 * robot.platform_mass * float(np.max(np.sum(b**2, axis=1)))  # copacabana's ratio
        robot = robot.replace(platform_inertia=plausible * np.eye(3))
        assert design_warnings(robot) == []
        share, err = _closed_loop(robot)
    assert share["apc"] >= 0.99, f"APC inside its limits in only {100 * share['apc']:.1f} % of the cycles"
    assert err["apc"] <= 1.5 * err["std"] + 1e-3, err


def test_generated_scenario_file_reloads_and_reproduces_the_run(tmp_path):
    """scenario.toml as written by the CLI reloads (from another folder too: an absolute robot path) and
    gives the same run, bit for bit."""
    robot = _robot(GENERATED["CAROCA"])
    sc, notes = scenario_for_robot(robot)
    path = tmp_path / "far" / "away" / "scenario.toml"
    path.parent.mkdir(parents=True)
    path.write_text(scenario_toml(sc, robot, notes))
    again = load_scenario(path)
    assert again.object == sc.object and again.trajectory == sc.trajectory and again.eta == sc.eta
    a = run_handling(robot, sc, "apc", duration=1.5)
    b = run_handling(_robot(again.robot), again, "apc", duration=1.5)
    np.testing.assert_array_equal(a.forces_measured, b.forces_measured)
    np.testing.assert_array_equal(a.true_pose, b.true_pose)


def test_a_scenario_file_without_the_task_gets_it_derived(tmp_path):
    """A file that sets the controller only: the task is derived for its robot; one that sets a trajectory
    keeps its own."""
    f = tmp_path / "ctl.toml"
    robot_file = GENERATED["CAROCA"]
    f.write_text(f'format = "cablerobot-handling/1"\nrobot = "{robot_file}"\n[controller]\nkv = 12.0\n')
    sc = load_scenario(f)
    robot = _robot(sc.robot)
    done, notes = complete_scenario(sc, robot)
    gen, _ = scenario_for_robot(robot)
    assert notes and done.trajectory == gen.trajectory and done.object == gen.object
    assert done.controller.kv == 12.0  # the file's value stays
    kept, notes = complete_scenario(load_scenario("handling_short"), cr.load_robot("copacabana"))
    assert notes == [] and kept.object.mass == 15.2


def test_plan_check_stops_a_plan_the_cables_cannot_hold(tmp_path, capsys):
    """box8_handling is briefly infeasible (documented in the file): the plan check names the stretch,
    the pose and the cable; the CLI stops before writing anything, --force runs and marks the summary."""
    box = cr.load_robot(DATA / "box8.toml")
    chk = check_plan(box, load_scenario(DATA / "box8_handling.toml"), "apc", every=5)
    assert not chk.ok and chk.errors[0].kind == "infeasible"
    e = chk.errors[0]
    assert 7.0 < e.t < 10.0 and e.cable >= 0 and f"cable {e.cable + 1}" in e.text and "t = " in e.text
    out = tmp_path / "h"
    args = ["handling", "--scenario", str(DATA / "box8_handling.toml"), "--controller", "std",
            "--duration", "0.2", "--no-progress", "--csv-rate", "0", "--out", str(out)]  # fmt: skip
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "plan check:" in err[-1] and "--force runs it anyway" in err[-1] and not out.exists()
    assert main([*args, "--force"]) == 0
    import json

    summary = json.loads((out / "summary.json").read_text())
    assert summary["plan_check"]["forced"] and summary["plan_check"]["errors"]


def test_faults_are_timed_by_the_scenarios_phases():
    """The relative rule gives handling_short's own fault list back; on a generated task the faults move
    with its phases and lie inside its object's windows."""
    copa = cr.load_robot("copacabana")
    short = load_scenario("handling_short")
    relative = default_faults(short.with_changes(seed=7), copa)  # not the bundled file: the rule itself
    assert relative == DEFAULT_FAULTS
    sc, _ = scenario_for_robot(_robot(GENERATED["CAROCA"]))
    faults = default_faults(sc, _robot(GENERATED["CAROCA"]))
    moves = [p for p in sc.build_trajectory().phases if not p.is_dwell]
    assert moves[0].t_start < faults["sensor_bias"]["t_start"] < moves[0].t_end
    assert faults["jam_long"]["t_start"] == sc.object.unload_time
    sc.with_changes(faults=list(faults.values()))  # valid against this scenario's phases


def test_faults_run_on_a_scenario_timed_otherwise(tmp_path, capsys):
    """The bug of the issue: another timing than handling_short's made the bundled fault list invalid
    ("the jam must lie while the object hangs"), even for a file with no [[faults]]."""
    base = load_scenario("handling_short")
    later = base.model_dump(exclude={"source"}, exclude_none=True)
    shift = 2.0
    later["trajectory"]["initial_dwell"] += shift
    later["object"]["load_time"] += shift
    later["object"]["unload_time"] += shift
    later["duration"] += shift
    later["eta"] = [{"time": k["time"] + (shift if k["time"] > 0 else 0.0), "value": k["value"]}
                    for k in later["eta"]]  # fmt: skip
    import tomli_w

    f = tmp_path / "later.toml"
    f.write_text(tomli_w.dumps(later))
    out = tmp_path / "o"
    assert main(["faults", "--quick", "--no-progress", "--scenario", str(f), "--out", str(out)]) == 0
    md = (tmp_path / "o" / "faults.md").read_text()
    assert "cable_loss" in md and "sensor_dropout" in md


def test_handling_on_a_users_robot_writes_the_derived_scenario(tmp_path, capsys):
    out = tmp_path / "h"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["handling", GENERATED["IPAnema_2"], "--duration", "1.0", "--no-progress", "--csv-rate",
                     "0", "--out", str(out)]) == 0  # fmt: skip
    err = capsys.readouterr().err
    assert err.count("cablerobot: derived ") >= 5
    import json

    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario_file"] == "scenario.toml" and summary["derived"]
    assert load_scenario(out / "scenario.toml").object.mass > 0
    lo, hi = summary["controllers"]["apc"]["limits_N"]
    robot = _robot(GENERATED["IPAnema_2"])
    assert hi == pytest.approx(float(np.max(robot.f_max))) and lo > 0.0  # the controller's, not 0 N
    assert all(math.isfinite(v) for v in summary["controllers"]["apc"]["forces"]["max_force_N"])
