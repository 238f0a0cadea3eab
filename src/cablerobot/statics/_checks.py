"""Input validation shared by the robot-level statics functions (one place, clear errors)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from cablerobot.kinematics.inverse import KinematicsModel, _check_model, structure_matrix
from cablerobot.model.robot import Robot
from cablerobot.model.schema import MAX_MAGNITUDE
from cablerobot.statics.nullspace import _check_AT

__all__ = ["PreloadMethod", "Problem", "check_method", "prepare"]

PreloadMethod = Literal["exact", "slsqp", "cobyla"]
PRELOAD_METHODS: tuple[str, ...] = get_args(PreloadMethod)


def check_method(method: str) -> str:
    """Validate ``method`` of :func:`cablerobot.preload_forces`."""
    if method not in PRELOAD_METHODS:
        raise ValueError(f"method must be one of {PRELOAD_METHODS}, got {method!r}")
    return method


def _limits(robot: Robot, value: object, name: str) -> np.ndarray:
    arr = np.asarray(getattr(robot, name) if value is None else value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(robot.m, float(arr))
    if arr.shape[-1] != robot.m:
        raise ValueError(f"Expected `{name}` scalar or with shape (..., {robot.m}), got {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(np.abs(arr) > MAX_MAGNITUDE):
        raise ValueError(f"`{name}` must be finite with magnitude <= {MAX_MAGNITUDE:g} N")
    return arr


@dataclass(frozen=True)
class Problem:
    """Validated, broadcast inputs (batch shape ``batch``; ``pose_batch`` for ``AT``)."""

    AT: np.ndarray  # (*pose_batch, n, m)
    w_c: np.ndarray  # (*batch, n)
    f_min: np.ndarray  # (*batch, m)
    f_max: np.ndarray  # (*batch, m)
    eta: np.ndarray | None  # (*batch,)
    batch: tuple[int, ...]


def prepare(
    robot: Robot,
    poses: np.ndarray | None,
    w_c: np.ndarray,
    eta: object,
    f_min: object,
    f_max: object,
    model: KinematicsModel,
    AT: np.ndarray | None,
) -> Problem:
    """Check and broadcast the inputs of the preload and closed-form functions.

    Raises
    ------
    ValueError
        Naming the parameter: ``eta`` outside [0, 1] or non-finite, ``f_min >=
        f_max`` (naming the cable and batch index), wrong shapes.
    """
    _check_model(model)
    if AT is None:
        if poses is None:
            raise ValueError("either `poses` or `AT` must be given")
        AT = structure_matrix(robot, poses, model)
    else:
        AT = _check_AT(AT)
        if AT.shape[-2:] != (robot.n, robot.m):
            raise ValueError(f"Expected `AT` with shape (..., {robot.n}, {robot.m}), got {AT.shape}")
    w = np.asarray(w_c, dtype=float)
    if w.ndim == 0 or w.shape[-1] != robot.n:
        raise ValueError(
            f"Expected `w_c` with shape (..., {robot.n}) for robot {robot.name!r} ({robot.motion_pattern}), "
            f"got {w.shape}"
        )
    if not np.all(np.isfinite(w)) or np.any(np.abs(w) > MAX_MAGNITUDE):
        raise ValueError(f"`w_c` has non-finite values or values beyond +-{MAX_MAGNITUDE:g}")
    lo = _limits(robot, f_min, "f_min")
    hi = _limits(robot, f_max, "f_max")
    if eta is not None:
        e = np.asarray(eta, dtype=float)
        if not np.all(np.isfinite(e)) or np.any(e < 0.0) or np.any(e > 1.0):
            raise ValueError(f"eta must lie in [0, 1], got {eta!r}")
    else:
        e = None
    shapes = [AT.shape[:-2], w.shape[:-1], lo.shape[:-1], hi.shape[:-1]] + (
        [e.shape] if e is not None else []
    )
    try:
        batch = np.broadcast_shapes(*shapes)
    except ValueError:
        raise ValueError(
            f"batch shapes do not broadcast: poses/AT {AT.shape[:-2]}, w_c {w.shape[:-1]}, "
            f"f_min {lo.shape[:-1]}, f_max {hi.shape[:-1]}" + (f", eta {e.shape}" if e is not None else "")
        ) from None
    lo = np.broadcast_to(lo, (*batch, robot.m))
    hi = np.broadcast_to(hi, (*batch, robot.m))
    bad = lo >= hi
    if np.any(bad):
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        where = f" at batch index {idx[:-1]}" if idx[:-1] else ""
        raise ValueError(
            f"f_min must be < f_max: {robot.cable_label(idx[-1])} has f_min = {lo[idx]:g} N >= "
            f"f_max = {hi[idx]:g} N{where}"
        )
    w = np.broadcast_to(w, (*batch, robot.n))
    e = None if e is None else np.broadcast_to(e, batch)
    return Problem(AT, w, lo, hi, e, batch)
