"""Every script in ``examples/`` runs (small sizes, ``--small``) and writes what its docstring promises."""

from __future__ import annotations

import ast
import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

#: each example and the files it must write
OUTPUTS = {
    "bring_your_own_robot.py": ["my_robot.toml", "my_robot_saved.toml", "summary.txt"],
    "forces_along_trajectory.py": ["forces.csv", "forces.png"],
    "own_control_loop.py": ["loop.csv"],
    "stiffness_and_workspace.py": ["workspace.npz", "summary.json"],
    "view_from_python.py": ["robot.html", "robot.png", "slack.png", "workspace.html", "run.html"],
}


def test_every_example_is_listed_and_documented():
    scripts = sorted(p.name for p in EXAMPLES.glob("*.py") if not p.name.startswith("_"))
    assert scripts == sorted(OUTPUTS)
    for name in scripts:
        doc = ast.get_docstring(ast.parse((EXAMPLES / name).read_text()))
        assert doc and "What it shows" in doc and "Run it" in doc and f"examples/{name}" in doc, name


def _run(name: str, out: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "CABLEROBOT_EXAMPLES_SMALL": "1", "MPLBACKEND": "Agg",
           "PYTHONDONTWRITEBYTECODE": "1"}  # no __pycache__ in examples/
    return subprocess.run([sys.executable, str(EXAMPLES / name), "--out", str(out)], capture_output=True,
                          text=True, timeout=180, cwd=str(out.parent), env=env)


@pytest.mark.parametrize("name", sorted(OUTPUTS))
def test_example_runs(name, tmp_path):
    pytest.importorskip("matplotlib")
    if name == "view_from_python.py":
        pytest.importorskip("plotly")
    out = tmp_path / "out"
    proc = _run(name, out)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr
    for f in OUTPUTS[name]:
        assert (out / f).is_file() and (out / f).stat().st_size > 0, f
    check = CHECKS.get(name)
    if check is not None:
        check(out, proc.stdout)


def _check_own_robot(out: Path, stdout: str) -> None:
    import cablerobot as cr

    a, b = cr.load_robot(out / "my_robot.toml"), cr.load_robot(out / "my_robot_saved.toml")
    assert a.m == 8 and a.n == 6 and np.array_equal(a.platform_anchors, b.platform_anchors)
    assert "WireX file" in stdout and "CASPR file" in stdout  # the repository's copies (examples/_common.py)


def _check_forces(out: Path, stdout: str) -> None:
    import cablerobot as cr

    with open(out / "forces.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    robot = cr.load_robot("copacabana")
    poses = data[:, 1:7]
    f = data[:, [header.index(f"f{i + 1}_eta0.8") for i in range(robot.m)]]
    # the forces written balance the platform and the payload (independently of how they were solved)
    w = cr.gravity_wrench(robot, poses, payload_mass=15.2)
    AT = cr.structure_matrix(robot, poses)
    assert np.allclose(np.einsum("kij,kj->ki", AT, f), w, atol=1e-3)
    assert np.all(f >= robot.f_min - 1e-3) and np.all(f <= robot.f_max + 1e-3)


def _check_loop(out: Path, stdout: str) -> None:
    data = np.loadtxt(out / "loop.csv", delimiter=",", skiprows=1)
    assert data.shape[0] >= 50 and np.all(np.isfinite(data))
    assert data[0, 1] == pytest.approx(0.2, abs=0.01) and data[-1, 1] > 0.7  # eta ramps up
    assert np.all(data[:, 2] > 0) and np.max(data[:, 5]) < 0.01  # cables taut, within 10 mm


def _check_workspace(out: Path, stdout: str) -> None:
    with np.load(out / "workspace.npz") as z:
        feas = z["total_orientation_feasible"]
        assert feas.shape[0] == 2 and feas.any() and not feas.all()


def _check_view(out: Path, stdout: str) -> None:
    for f in ("robot.html", "workspace.html", "run.html"):
        text = (out / f).read_text(encoding="utf-8")
        assert "Plotly.newPlot" in text and "<script src=\"http" not in text, f
    assert "cable 5 slack" in stdout and "cable 3 over" in stdout


CHECKS = {
    "bring_your_own_robot.py": _check_own_robot,
    "forces_along_trajectory.py": _check_forces,
    "own_control_loop.py": _check_loop,
    "stiffness_and_workspace.py": _check_workspace,
    "view_from_python.py": _check_view,
}
