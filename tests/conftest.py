"""Shared fixtures: the repository's copy of the community robot files and the bundled robots with interior
pose samplers."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from tests.community_data import COMMUNITY

from cablerobot import Robot, load_robot

ROOT = Path(__file__).resolve().parents[1]

# ---- the suite never reads ../shared: a fresh clone has none; its data are in tests/data/community ----
_OUTSIDE = os.path.join(str(ROOT.parent), "shared")
_WATCHED_EVENTS = frozenset({"open", "os.listdir", "os.scandir"})


def _refuse_shared(event: str, args: tuple) -> None:
    """Audit hook: opening or listing anything under ``../shared`` fails the test that does it."""
    if event not in _WATCHED_EVENTS or not args or not isinstance(args[0], (str, os.PathLike)):
        return
    path = os.path.abspath(os.fspath(args[0]))
    if path == _OUTSIDE or path.startswith(_OUTSIDE + os.sep):
        raise PermissionError(f"a test read {path}: a fresh clone has no ../shared; use the copies in "
                              "tests/data/community (tests/community_data.py)")


sys.addaudithook(_refuse_shared)

#: per bundled robot: (low, high) of a box of interior poses, in the robot's pose convention (m, rad)
INTERIOR_BOXES: dict[str, tuple[list[float], list[float]]] = {
    "copacabana": ([-0.4, -0.4, 0.5, -0.15, -0.15, -0.15], [0.4, 0.4, 1.8, 0.15, 0.15, 0.15]),
    "planar4": ([-0.5, -0.5, -0.3], [0.5, 0.5, 0.3]),
    "pointmass4": ([-0.4, -0.4, 0.8], [0.4, 0.4, 2.0]),
}


@pytest.fixture(scope="session")
def community_dir() -> Path:
    """``tests/data/community``: the WireX and CASPR robot files and the WireX reference values."""
    return COMMUNITY


@pytest.fixture(scope="session")
def copacabana() -> Robot:
    return load_robot("copacabana")


@pytest.fixture(scope="session")
def planar4() -> Robot:
    return load_robot("planar4")


@pytest.fixture(scope="session")
def pointmass4() -> Robot:
    return load_robot("pointmass4")


@pytest.fixture(scope="session", params=sorted(INTERIOR_BOXES))
def bundled_robot(request: pytest.FixtureRequest) -> Robot:
    """Each bundled robot in turn (copacabana, planar4, pointmass4)."""
    return load_robot(request.param)


@pytest.fixture(scope="session")
def interior_poses() -> Callable[..., np.ndarray]:
    """``interior_poses(robot, rng, k=None)``: uniform poses in the robot's interior box, ``(k, pose_size)``
    (or ``(pose_size,)`` for ``k=None``); the robot must be a bundled one."""

    def sample(robot: Robot, rng: np.random.Generator, k: int | None = None) -> np.ndarray:
        lo, hi = (np.array(v) for v in INTERIOR_BOXES[robot.name])
        shape = (robot.pose_size,) if k is None else (k, robot.pose_size)
        return lo + (hi - lo) * rng.random(shape)

    return sample


def _rz_rx(psi: float, alpha: float) -> np.ndarray:
    from cablerobot import rotation_matrix

    return rotation_matrix([alpha, 0.0, psi])


@pytest.fixture(scope="session", params=["3R3T", "1R2T", "3T"])
def pulley_robot(request: pytest.FixtureRequest) -> Robot:
    """A robot with pulleys for each motion pattern: copacabana, and planar4 / pointmass4 given
    pulleys (r_p = 0.05 m) whose swivel axes keep the interior boxes away from the axes (planar:
    axes in the x-y plane, along +y at the top and -y at the bottom corners)."""
    if request.param == "3R3T":
        return load_robot("copacabana")
    if request.param == "1R2T":
        r = load_robot("planar4")
        rots = [_rz_rx(0.0 if a[1] > 0 else np.pi, -np.pi / 2) for a in r.frame_anchors]
    else:
        r = load_robot("pointmass4")
        ry90 = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # swivel axis +x (floor cable)
        rots = [np.eye(3)] * 3 + [ry90]
    return r.replace(pulley_radii=np.full(r.m, 0.05), pulley_rotations=np.array(rots))


# ---- hypothesis profiles (fuzz tests, tests/fuzz/strategies.py scales budgets by max_examples / 100) ----
from hypothesis import settings  # noqa: E402

settings.register_profile("ci", max_examples=100, derandomize=True, deadline=None, print_blob=True)
# campaign: scripts/fuzz_campaign.py sets CABLEROBOT_FUZZ_MAX_EXAMPLES (100 = the ci budget)
_CAMPAIGN_EXAMPLES = int(os.environ.get("CABLEROBOT_FUZZ_MAX_EXAMPLES", "5000"))
settings.register_profile("campaign", max_examples=_CAMPAIGN_EXAMPLES, derandomize=False, deadline=None,
                          database=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
