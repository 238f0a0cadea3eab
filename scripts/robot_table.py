"""Print the markdown table of every community robot file (``tests/data/community``) and the bundled robots.

Columns: file, m, n, motion pattern, the warnings its import gives (one line each, shortened), and the
feasible share of the default workspace grid (``WorkspaceGrid.default``, no rotation, no payload, the
robot's limits) at eta = 0.5. The table in ``docs/robot-format.md`` ("Robots tested") is its output::

    .venv/bin/python scripts/robot_table.py [--data tests/data/community]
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    community = Path(__file__).resolve().parents[1] / "tests" / "data" / "community"
    parser.add_argument("--data", default=str(community))
    args = parser.parse_args()
    data = Path(args.data)
    sources = [(name, f"bundled `{name}`") for name in cr.bundled_robots()]
    sources += [(str(p), f"`wirex/{p.name}`") for p in sorted((data / "wirex").glob("*.wcrfx"))]
    sources += [(str(p.parent), f"`caspr/{p.parent.name}/`")
                for p in sorted((data / "caspr").glob("*/*_cables.xml"))]
    print("| file | m | n | motion pattern | warnings on import | feasible share of the default grid, "
          "eta 0.5 |")
    print("|---|---|---|---|---|---|")
    t0 = time.perf_counter()
    for source, label in sources:
        print(_row(source, label), flush=True)
    print(f"\n({len(sources)} robots, {time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
