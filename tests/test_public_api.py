"""The public API names fixed by the foundation issue (signatures may grow, names may not go)."""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np

import cablerobot

#: names the foundation promises at the top level
FOUNDATION_NAMES = {
    "load_robot",
    "save_robot",
    "bundled_robots",
    "Robot",
    "cable_lengths",
    "cable_geometry",
    "CableGeometry",
    "structure_matrix",
    "forward_kinematics",
    "forward_kinematics_from_motor_angles",
    "ForwardKinematicsResult",
    "motor_angles_from_lengths",
    "lengths_from_motor_angles",
    "rotation_matrix",
    "euler_rate_matrix",
    "full_poses",
    "CableRobotError",
    "ModelError",
    "PoseError",
    "InfeasibleError",
    "ScenarioError",
}


def test_foundation_names_are_exported():
    missing = FOUNDATION_NAMES - set(cablerobot.__all__)
    assert not missing, f"missing from cablerobot.__all__: {sorted(missing)}"
    for name in cablerobot.__all__:
        assert hasattr(cablerobot, name), name
    assert len(cablerobot.__all__) == len(set(cablerobot.__all__)), "duplicate names in __all__"


def _params(func):
    return {name: p.default for name, p in inspect.signature(func).parameters.items()}


def test_signatures_of_the_issue():
    assert list(_params(cablerobot.load_robot)) == ["name_or_path", "motion_pattern", "cable_set"]
    for func in (cablerobot.cable_lengths, cablerobot.structure_matrix):
        p = _params(func)
        assert list(p)[:3] == ["robot", "poses", "model"] and p["model"] == "pulley"
    p = _params(cablerobot.forward_kinematics)
    assert list(p)[:4] == ["robot", "lengths", "guess", "model"]
    assert p["guess"] is None and p["model"] == "pulley"


def test_result_and_robot_attributes():
    fields = {f.name for f in dataclasses.fields(cablerobot.ForwardKinematicsResult)}
    assert {"pose", "success", "residual", "iterations"} <= fields
    robot = cablerobot.load_robot("copacabana")
    assert (robot.m, robot.n, robot.redundancy) == (8, 6, 2)
    for attr in (
        "frame_anchors",
        "platform_anchors",
        "pulley_radii",
        "pulley_rotations",
        "drum_radii",
        "gear_ratios",
        "motor_inertias",
        "EA",
        "damping",
        "f_min",
        "f_max",
        "platform_mass",
        "platform_cog",
        "platform_inertia",
        "gravity",
        "motion_pattern",
        "pose_size",
        "has_pulleys",
    ):
        assert hasattr(robot, attr), attr
    AT = cablerobot.structure_matrix(robot, np.tile([0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (2, 1)))
    assert AT.shape == (2, robot.n, robot.m)


def test_errors_subclass_builtins():
    assert issubclass(cablerobot.ModelError, ValueError)
    assert issubclass(cablerobot.PoseError, ValueError)
    assert issubclass(cablerobot.InfeasibleError, RuntimeError)
    assert issubclass(cablerobot.ScenarioError, ValueError)
    for cls in (
        cablerobot.ModelError,
        cablerobot.PoseError,
        cablerobot.InfeasibleError,
        cablerobot.ScenarioError,
    ):
        assert issubclass(cls, cablerobot.CableRobotError)


def test_console_script_entry_point():
    from importlib.metadata import entry_points

    eps = {ep.name: ep.value for ep in entry_points(group="console_scripts")}
    assert eps.get("cablerobot") == "cablerobot.cli.main:main"


def test_one_pose_planners_are_exported():
    for name in ("PreloadPlanner", "KinematicsPlanner", "PlannerResult"):
        assert name in cablerobot.__all__, name
    p = _params(cablerobot.PreloadPlanner)
    assert list(p) == ["robot", "f_min", "f_max", "model"] and p["model"] == "pulley"
    assert list(_params(cablerobot.PreloadPlanner.solve))[1:4] == ["pose", "w_c", "eta"]
    assert list(_params(cablerobot.KinematicsPlanner)) == ["robot", "model"]


def test_the_export_lives_in_deploy():
    """``cablerobot export-c``'s library: ``cablerobot.deploy`` (issue 18 item 7), no module left at the
    old path ``cablerobot.studies.export_c`` (pre-1.0: no shim)."""
    import importlib.util

    import cablerobot.deploy as deploy

    names = {"ControllerParameters", "ExportResult", "controller_parameters", "export_c", "source_text"}
    assert names <= set(deploy.__all__)
    for name in deploy.__all__:
        assert hasattr(deploy, name), name
    assert list(_params(deploy.export_c)) == ["robot", "out_dir", "controller", "scenario"]
    assert list(_params(deploy.controller_parameters)) == ["robot", "scenario", "controller"]
    assert importlib.util.find_spec("cablerobot.studies.export_c") is None
    # the host templates are package data beside the code that reads them
    host = deploy.export.host_templates()
    assert all((host / name).is_file() for name in deploy.export.HOST_FILES)
