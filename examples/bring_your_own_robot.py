"""Bring your own robot: describe it in a TOML file, load it, check it, and import WireX / CASPR files.

What it shows
-------------
1. A spatial robot with 8 cables written as a TOML file (``docs/robot-format.md``): a 4 m x 3 m x 3 m frame,
   a 0.4 m box platform, cables crossed as on COPacabana; SI units, cables numbered from 1.
2. ``cr.load_robot`` on that file, the summary ``cablerobot info`` prints, cable lengths and the structure
   matrix ``A^T`` at a pose, the exact preload for gravity (``A^T f = w_c`` checked), and the same robot
   saved again with ``cr.save_robot`` and reloaded (a round trip).
3. A WireX ``.wcrfx`` file and a CASPR model from the repository's ``tests/data/community`` (or the folder
   ``CABLEROBOT_COMMUNITY_DATA`` names; a folder without them skips that part with a message), loaded with
   the same ``cr.load_robot``.

Run it
------
``python examples/bring_your_own_robot.py [--out DIR] [--small]``; writes ``my_robot.toml``,
``my_robot_saved.toml`` and ``summary.txt`` into ``DIR`` (default ``example-output/bring_your_own_robot``).
"""

from __future__ import annotations

import numpy as np
from _common import COMMUNITY_DATA, parse_args

import cablerobot as cr
from cablerobot.cli.info import format_robot_summary

# frame anchors (m) and platform anchors (m, platform frame); cable i runs from a_i to b_i
FRAME = [(2.0, 1.5, 3.0), (-2.0, 1.5, 3.0), (-2.0, -1.5, 3.0), (2.0, -1.5, 3.0),
         (2.0, 1.5, 0.0), (-2.0, 1.5, 0.0), (-2.0, -1.5, 0.0), (2.0, -1.5, 0.0)]
PLATFORM = [(-0.2, -0.2, 0.2), (0.2, -0.2, 0.2), (0.2, 0.2, 0.2), (-0.2, 0.2, 0.2),
            (-0.2, -0.2, -0.2), (0.2, -0.2, -0.2), (0.2, 0.2, -0.2), (-0.2, 0.2, -0.2)]


def robot_toml() -> str:
    """The robot as text in this package's TOML format."""
    lines = [
        'format = "cablerobot-robot/1"',
        'name = "my_robot"',
        'description = "Example: 8 cables, 4 x 3 x 3 m frame, 0.4 m box platform (examples/)."',
        'motion_pattern = "3R3T"',
        "gravity = [0.0, 0.0, -9.81]",
        "",
        "[platform]",
        "mass = 12.0",
        "center_of_gravity = [0.0, 0.0, 0.0]",
        "inertia = [[0.32, 0.0, 0.0], [0.0, 0.32, 0.0], [0.0, 0.0, 0.32]]",
        "",
        "[cable_defaults]",
        "f_min = 20.0",
        "f_max = 1500.0",
        "EA = 300000.0",
        "damping = 50.0",
        "drum_radius = 0.04",
        "gear_ratio = 8.0",
        "motor_inertia = 2e-4",
        "motor_torque_max = 12.0",
        "motor_speed_max = 300.0",
    ]
    for i, (a, b) in enumerate(zip(FRAME, PLATFORM, strict=True)):
        lines += ["", "[[cables]]", f'name = "{i + 1}"', f"frame_anchor = {list(a)}",
                  f"platform_anchor = {list(b)}"]
    return "\n".join(lines) + "\n"


def show(robot: cr.Robot, pose: np.ndarray) -> list[str]:
    """Lengths, A^T and the exact preload of ``robot`` at ``pose``, as lines of text."""
    lengths = cr.cable_lengths(robot, pose)
    AT = cr.structure_matrix(robot, pose)
    w_c = cr.gravity_wrench(robot, pose)
    res = cr.preload_forces(robot, pose, w_c, eta=0.5)
    assert res.feasible and np.allclose(AT @ res.forces, w_c, atol=1e-6 * max(1.0, np.abs(w_c).max()))
    return [
        f"{robot.name}: pose {np.round(pose, 4).tolist()}",
        "  cable lengths [m]: " + " ".join(f"{robot.cable_label(i)}={v:.4f}" for i, v in enumerate(lengths)),
        f"  A^T: shape {AT.shape}, rank {np.linalg.matrix_rank(AT)}",
        "  exact preload eta=0.5 [N]: " + " ".join(f"{v:.1f}" for v in res.forces),
    ]


def first_file(folder, pattern):
    """The first file matching ``pattern`` in ``folder`` (sorted), or None."""
    found = sorted(folder.glob(pattern)) if folder.is_dir() else []
    return found[0] if found else None


def main() -> None:
    args = parse_args(__doc__, "bring_your_own_robot")
    path = args.out / "my_robot.toml"
    path.write_text(robot_toml(), encoding="utf-8")
    robot = cr.load_robot(path)
    out = [format_robot_summary(robot), ""]
    pose = np.array([0.2, -0.1, 1.5, 0.0, 0.0, np.radians(5.0)])
    out += show(robot, pose)

    saved = cr.save_robot(robot, args.out / "my_robot_saved.toml", overwrite=True)
    again = cr.load_robot(saved)
    assert np.allclose(again.frame_anchors, robot.frame_anchors)
    assert np.allclose(cr.cable_lengths(again, pose), cr.cable_lengths(robot, pose))
    out.append(f"  saved and reloaded: {saved.name} gives the same anchors and lengths")

    # community files: WireX (.wcrfx) and CASPR (a folder with *_cables.xml)
    wirex = first_file(COMMUNITY_DATA / "wirex", "COPacabana*.wcrfx") or first_file(
        COMMUNITY_DATA / "wirex", "*.wcrfx"
    )
    caspr = first_file(COMMUNITY_DATA / "caspr", "*/*_cables.xml")
    for label, f in (("WireX", wirex), ("CASPR", caspr)):
        if f is None:
            out.append(f"\n{label}: no file under {COMMUNITY_DATA}; skipped (put the community data there)")
            continue
        other = cr.load_robot(f)
        out += ["", f"{label} file {f.name}: {other.name}, {other.motion_pattern}, m = {other.m}, "
                    f"n = {other.n}, redundancy {other.redundancy}, pulleys: {other.has_pulleys}"]
    text = "\n".join(out)
    (args.out / "summary.txt").write_text(text + "\n", encoding="utf-8")
    print(text)
    print(f"\nwrote {path}, {saved} and {args.out / 'summary.txt'}")


if __name__ == "__main__":
    main()
