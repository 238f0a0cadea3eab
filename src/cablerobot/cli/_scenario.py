"""The handling scenario of ``handling`` and ``faults``: given, completed for the robot, or generated.

- ``--scenario`` given: that scenario; a file that leaves the whole task out (``trajectory``,
  ``object``, ``eta``, ``duration``) gets the task derived for its robot
  (:func:`cablerobot.simulation.robot_scenario.complete_scenario`).
- no ``--scenario``: on the bundled copacabana (or a file with the same robot) the paper's bundled
  scenario; on any other robot the task generated for it
  (:func:`~cablerobot.simulation.robot_scenario.scenario_for_robot`), written to ``--out`` as
  ``scenario.toml`` to edit and rerun.

Then the plan is checked before the simulation (:func:`cablerobot.simulation.precheck.check_plan`):
an error stops the command with one line (exit 2) unless ``--force``; warnings are printed.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cablerobot.atomic import atomic_write_text

__all__ = ["HandlingSetup", "check_handling_plan", "check_memory_budget", "check_memory_options",
           "handling_setup", "write_scenario"]

#: file the derived scenario is written to in ``--out``
SCENARIO_FILE = "scenario.toml"


@dataclass
class HandlingSetup:
    """What the command runs: the scenario, the robot, and what was derived."""

    scenario: Any
    robot: Any
    notes: list[str] = field(default_factory=list)

    @property
    def derived(self) -> bool:
        return bool(self.notes)


def handling_setup(args: Any, default_scenario: str) -> HandlingSetup:
    """The scenario and robot of a ``handling`` / ``faults`` command (see the module docstring).

    Parameters
    ----------
    args : argparse.Namespace
        With ``robot``, ``scenario``, ``motion_pattern``, ``cable_set``.
    default_scenario : str
        Bundled scenario for copacabana without ``--scenario``.
    """
    from cablerobot.cli._common import DEFAULT_ROBOT, load_cli_robot, robot_for_scenario
    from cablerobot.model.identity import same_robot
    from cablerobot.model.io import load_robot
    from cablerobot.simulation import bundled_scenarios, load_scenario
    from cablerobot.simulation.robot_scenario import complete_scenario, scenario_for_robot

    known = bundled_scenarios()
    if args.scenario is not None:
        if args.scenario not in known and not Path(args.scenario).is_file():
            raise FileNotFoundError(f"--scenario {args.scenario}: no such file nor a bundled scenario "
                                    f"({', '.join(known)})")  # fmt: skip
        scenario = load_scenario(args.scenario)  # validate before touching --out
        robot = load_cli_robot(robot_for_scenario(args.robot, scenario), motion_pattern=args.motion_pattern,
                               cable_set=args.cable_set)  # fmt: skip
        if args.scenario in known:
            return HandlingSetup(scenario, robot)
        scenario, notes = complete_scenario(scenario, robot)
        return HandlingSetup(scenario, robot, notes)
    robot = load_cli_robot(args.robot or DEFAULT_ROBOT, motion_pattern=args.motion_pattern,
                           cable_set=args.cable_set)  # fmt: skip
    if same_robot(robot, load_robot(DEFAULT_ROBOT)):
        return HandlingSetup(load_scenario(default_scenario), robot)
    scenario, notes = scenario_for_robot(robot)
    return HandlingSetup(scenario, robot, notes)


def write_scenario(setup: HandlingSetup, out: Path, controller: str = "apc") -> Path | None:
    """Write the derived scenario to ``out / scenario.toml`` (None if nothing was derived); print the
    derived value groups, one line each."""
    if not setup.derived:
        return None
    from cablerobot.simulation.robot_scenario import scenario_toml

    for line in setup.notes:
        print(f"cablerobot: derived {line}", file=sys.stderr)
    path = out / SCENARIO_FILE
    kind = controller if controller in ("std", "apc") else "apc"
    atomic_write_text(path, scenario_toml(setup.scenario, setup.robot, setup.notes, kind))
    return path


def check_memory_options(args: Any) -> None:
    """``--log-every`` and ``--max-memory`` of ``handling``/``faults``, before anything is loaded.

    Raises
    ------
    ValueError
        A ``--log-every`` below 1 or a ``--max-memory`` that is not a positive number.
    """
    import math

    if args.log_every < 1:
        raise ValueError(f"--log-every must be a positive integer, got {args.log_every}")
    if args.max_memory is not None and not (math.isfinite(args.max_memory) and args.max_memory > 0):
        raise ValueError(f"--max-memory must be a positive number of GB, got {args.max_memory:g}")


def check_memory_budget(args: Any, setup: HandlingSetup, controllers: tuple[str, ...], shorter: str,
                        shorter_scenario: str | None = None, **estimate: Any) -> None:
    """The run's memory estimate printed (one line on stdout) and a run above the ``--max-memory`` budget
    refused (:meth:`~cablerobot.studies.handling.HandlingEstimate.check`), before anything of the run's
    size is allocated; ``estimate`` goes to :func:`~cablerobot.studies.handling.estimate_handling`.

    Raises
    ------
    ScenarioError
        The estimate is above the budget (names it and the ``--log-every`` that fits).
    """
    # what the run imports anyway, loaded before the estimate takes the process's memory as its baseline
    import cablerobot.studies.handling_io
    import cablerobot.studies.handling_summary
    import cablerobot.studies.report_utils  # noqa: F401
    from cablerobot.studies.handling import default_max_memory, estimate_handling

    est = estimate_handling(setup.robot, setup.scenario, controllers, log_every=args.log_every, **estimate)
    print(est.describe(), flush=True)
    est.check(default_max_memory() if args.max_memory is None else args.max_memory * 1e9, shorter,
              shorter_scenario)


def check_handling_plan(setup: HandlingSetup, controllers: tuple[str, ...], force: bool) -> dict[str, Any]:
    """Run the plan check and print its lines to stderr; the summary's ``plan_check`` entry.

    Raises
    ------
    ScenarioError
        The first error, unless ``force`` (then the run goes on and the entry says ``forced``).
    """
    from cablerobot.errors import ScenarioError
    from cablerobot.simulation.precheck import check_plan

    kind = "apc" if "apc" in controllers else "std"
    chk = check_plan(setup.robot, setup.scenario, kind)
    for w in chk.warnings:
        print(f"cablerobot: warning: {w.text}", file=sys.stderr)
    if chk.errors and not force:
        raise ScenarioError(chk.errors[0].text + " (--force runs it anyway)")
    for e in chk.errors:
        print(f"cablerobot: warning: {e.text}; running it anyway (--force)", file=sys.stderr)
    return {"errors": [e.text for e in chk.errors], "warnings": [w.text for w in chk.warnings],
            "forced": bool(chk.errors), "poses_checked": chk.poses_checked}  # fmt: skip
