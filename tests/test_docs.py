"""The API reference (``docs/api``, Sphinx + numpydoc + autodoc) builds without a single warning."""

from __future__ import annotations

import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
API = ROOT / "docs" / "api"

def _public_modules() -> list[str]:
    import cablerobot

    return sorted(
        m.name for m in pkgutil.walk_packages(cablerobot.__path__, "cablerobot.")
        if not any(part.startswith("_") for part in m.name.split(".")) and m.name != "cablerobot.data"
    )


def test_every_public_module_has_a_page():
    text = "\n".join(p.read_text() for p in API.glob("*.rst"))
    missing = [m for m in _public_modules() if f".. automodule:: {m}\n" not in text]
    assert missing == []


@pytest.mark.slow
def test_docs_build_without_warnings(tmp_path):
    pytest.importorskip("sphinx")
    pytest.importorskip("numpydoc")
    out = tmp_path / "html"
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", "-d",
         str(tmp_path / "doctrees"), str(API), str(out)],
        capture_output=True, text=True, timeout=600, cwd=str(ROOT),
    )
    # -W turns Sphinx warnings into a failing exit code; numpydoc's own parse warnings are Python
    # warnings on stderr, which -W does not see: count them too
    problems = [line for line in proc.stderr.splitlines()
                if "WARNING" in line or "ERROR" in line or "Warning:" in line]
    assert proc.returncode == 0 and problems == [], "\n".join(problems or [proc.stderr[-3000:]])
    # the pages hold the objects, documented from their docstrings
    sim = (out / "simulation.html").read_text(encoding="utf-8")
    plant = "cablerobot.simulation.plant.Plant"
    run = "cablerobot.simulation.runner.run_handling"
    for anchor in (plant, f"{plant}.advance", f"{plant}.motor_angles", run):
        assert f'id="{anchor}"' in sim, anchor
    assert "Plant state and sensor readings" in sim and "f_winch" in sim
    statics = (out / "statics.html").read_text(encoding="utf-8")
    assert 'id="cablerobot.statics.preload.preload_forces"' in statics
    assert 'id="cablerobot.statics.planner.PreloadPlanner.solve"' in statics
    deploy = (out / "deploy.html").read_text(encoding="utf-8")
    for anchor in ("cablerobot.deploy.export.export_c", "cablerobot.deploy.parameters.controller_parameters",
                   "cablerobot.deploy.header.params_header"):  # fmt: skip
        assert f'id="{anchor}"' in deploy, anchor
