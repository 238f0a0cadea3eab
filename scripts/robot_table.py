"""Print the markdown table of every community robot file (``tests/data/community``) and the bundled robots.

Columns: file, m, n, motion pattern, the warnings its import gives (one line each, shortened), and the
feasible share of the default workspace grid (``WorkspaceGrid.default``, no rotation, no payload, the
robot's limits) at eta = 0.5. The table in ``docs/robot-format.md`` ("Robots tested") is its output::

    .venv/bin/python scripts/robot_table.py [--data tests/data/community]

``--handling`` prints the second table there instead ("The handling task on each robot"): per spatial
robot, the handling task generated for it (``cablerobot handling ROBOT``) or the one line why none is,
and for a generated one both controllers in closed loop: the share of control samples with a measured
force more than 10 N outside the controller's limits, outside the jam (and 0.5 s after it), and APC's
largest position error over STD's.
"""

from __future__ import annotations

import argparse
import re
import time
import warnings
from pathlib import Path

import cablerobot as cr
from cablerobot.analysis import WorkspaceGrid, compute_workspace


def _short(message: str) -> str:
    """A warning without its file name and cable set, its first clause, at most 80 characters."""
    text = " ".join(message.split())
    head, sep, rest = text.partition(": ")
    if sep and ("/" in head or head.endswith((".xml", ".wcrfx", ".toml", ".json"))):
        text = rest
    text = re.sub(r"^cable set '[^']*': ", "", text).split("; ")[0]
    return text if len(text) <= 80 else text[:77] + "..."


def _row(source: str, label: str) -> str:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = cr.load_robot(source)
    grid = WorkspaceGrid.default(robot)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        res = compute_workspace(robot, grid, [0.5], keep_forces=False, num_workers=1)
    share = float(res.feasible.mean())
    notes = "<br>".join(_short(str(w.message)) for w in caught) or "none"
    return (f"| {label} | {robot.m} | {robot.n} | {robot.motion_pattern} | {notes} | "
            f"{100 * share:.1f} % of {grid.size} |")


def _outside(log, jam: tuple[float, float], band: float = 10.0) -> float:
    import numpy as np

    keep = ~((log.t >= jam[0]) & (log.t <= jam[1] + 0.5))
    f = log.forces_measured[keep]
    return float(np.any((f < log.f_min - band) | (f > log.f_max + band), axis=1).mean())


def _handling_row(source: str, label: str) -> str | None:
    import numpy as np

    from cablerobot.errors import ScenarioError
    from cablerobot.simulation import run_handling
    from cablerobot.simulation.robot_scenario import scenario_for_robot

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = cr.load_robot(source)
        if robot.motion_pattern != "3R3T":
            return None
        try:
            sc, _ = scenario_for_robot(robot)
        except ScenarioError as exc:
            why = str(exc).split(": ", 1)[-1].split(";")[0].split(" (")[0]
            return f"| {label} | none: {why} | | | | | |"
        jam = (sc.jam_start(), sc.jam_start() + sc.object.jam_duration)
        logs = {c: run_handling(robot, sc, c) for c in (("std", "apc") if robot.m > robot.n else ("std",))}
    err = {c: float(np.max(np.linalg.norm(lg.true_pose[:, :3] - lg.target_pose[:, :3], axis=1)))
           for c, lg in logs.items()}  # fmt: skip
    std = f"{100 * _outside(logs['std'], jam):.1f} %"
    apc = f"{100 * _outside(logs['apc'], jam):.1f} %" if "apc" in logs else "- (m = n)"
    ratio = f"{err['apc'] / err['std']:.2f}" if "apc" in logs else "-"
    return (f"| {label} | generated | {sc.object.mass:g} | {sc.total_duration():.1f} | {apc} | {std} | "
            f"{ratio} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    community = Path(__file__).resolve().parents[1] / "tests" / "data" / "community"
    parser.add_argument("--data", default=str(community))
    parser.add_argument("--handling", action="store_true", help="the handling table instead")
    args = parser.parse_args()
    data = Path(args.data)
    sources = [(name, f"bundled `{name}`") for name in cr.bundled_robots()]
    sources += [(str(p), f"`wirex/{p.name}`") for p in sorted((data / "wirex").glob("*.wcrfx"))]
    sources += [(str(p.parent), f"`caspr/{p.parent.name}/`")
                for p in sorted((data / "caspr").glob("*/*_cables.xml"))]
    t0 = time.perf_counter()
    if args.handling:
        print("| file | handling task | object kg | duration s | APC outside limits | STD outside limits | "
              "APC / STD max position error |")
        print("|---|---|---|---|---|---|---|")
        for source, label in sources:
            row = _handling_row(source, label)
            if row is not None:
                print(row, flush=True)
        print(f"\n({len(sources)} robots, {time.perf_counter() - t0:.1f} s)")
        return
    print("| file | m | n | motion pattern | warnings on import | feasible share of the default grid, "
          "eta 0.5 |")
    print("|---|---|---|---|---|---|")
    for source, label in sources:
        print(_row(source, label), flush=True)
    print(f"\n({len(sources)} robots, {time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
