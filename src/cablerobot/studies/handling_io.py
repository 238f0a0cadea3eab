"""Files of the handling task: a trace as a CSV table and as a compressed ``.npz`` (and back).

:func:`trace_table` lays a :class:`~cablerobot.studies.handling.HandlingTrace` out one
row per sample; :func:`save_trace_npz` and :func:`load_trace_npz` write it and read it
back.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cablerobot.atomic import atomic_path, deferred_interrupts
from cablerobot.studies.handling import HandlingTrace

if TYPE_CHECKING:
    from cablerobot.model.robot import Robot

__all__ = [
    "TraceRobot",
    "load_trace_npz",
    "save_trace_npz",
    "trace_robot",
    "trace_table",
]


def trace_table(trace: HandlingTrace, every: int = 1) -> tuple[list[str], list[list[Any]]]:
    """The trace as a CSV table, one row per sample (every ``every``-th sample).

    Columns: ``t``, ``<pose>_tar``, ``<pose>_fk``, ``<pose>_true``, ``f{i}_true``,
    ``f{i}_meas``, ``f{i}_tar`` (APC only), ``eta``, ``w0..w{n-1}``, ``feasible`` (APC only),
    ``phi_1..phi_m`` (the encoder angles the controller got, rad; traces with them), cables
    numbered from 1 as in the paper.
    """
    names = trace.pose_names
    m = trace.m
    header = ["t", *(f"{n}_tar" for n in names), *(f"{n}_fk" for n in names), *(f"{n}_true" for n in names),
              *(f"f{i + 1}_true" for i in range(m)), *(f"f{i + 1}_meas" for i in range(m))]
    cols = [trace.t[:, None], trace.pose_target, trace.pose_fk, trace.pose_true, trace.forces_true,
            trace.forces_measured]
    if trace.forces_target is not None:
        header += [f"f{i + 1}_tar" for i in range(m)]
        cols.append(trace.forces_target)
    header.append("eta")
    cols.append(np.asarray(trace.eta)[:, None])
    nw = np.shape(trace.wrench_observed)[1]
    header += [f"w{j}" for j in range(nw)]
    cols.append(trace.wrench_observed)
    if int(every) != every or every < 1:
        raise ValueError(f"every must be a positive integer, got {every!r}")
    data = np.hstack([np.asarray(c, dtype=float) for c in cols])[:: int(every)]
    rows = data.tolist()
    if trace.feasible is not None:
        header.append("feasible")
        for row, f in zip(rows, np.asarray(trace.feasible, bool)[:: int(every)], strict=True):
            row.append(bool(f))
    if trace.motor_angles is not None:
        header += [f"phi_{i + 1}" for i in range(m)]
        for row, phi in zip(rows, np.asarray(trace.motor_angles, dtype=float)[:: int(every)], strict=True):
            row.extend(phi.tolist())
    return header, rows


_NPZ_ARRAYS = ("t", "pose_target", "pose_fk", "pose_true", "forces_true", "forces_measured", "forces_target",
               "eta", "wrench_observed", "feasible", "step_times", "motor_angles")


def save_trace_npz(path: str | Path, trace: HandlingTrace, robot: Robot | None = None) -> Path:
    """Write the trace as a compressed ``.npz`` (arrays as in :class:`HandlingTrace`); returns the path.

    Parameters
    ----------
    path : str or Path
    trace : HandlingTrace
    robot : Robot, optional
        The robot the run was made with: its name and content fingerprint
        (:func:`cablerobot.model.identity.robot_fingerprint`) are recorded as ``robot_name`` and
        ``robot_fingerprint`` (read back by :func:`trace_robot`). Without it the file records no
        robot, as files written before the fingerprint.

    Returns
    -------
    Path
    """
    p = Path(path)
    arrays: dict[str, Any] = {k: np.asarray(getattr(trace, k)) for k in _NPZ_ARRAYS
                              if getattr(trace, k) is not None}
    arrays["controller"] = np.array(trace.controller)
    arrays["pose_names"] = np.array(trace.pose_names)
    arrays["wall_time"] = np.array(float(trace.wall_time))
    arrays["simulated_time"] = np.array(float(trace.simulated_time))
    arrays["exclude"] = np.array(trace.exclude, dtype=float).reshape(-1, 2)
    arrays["event_names"] = np.array(list(trace.events), dtype=str)
    arrays["event_times"] = np.array(list(trace.events.values()), dtype=float)
    ce = trace.control_events
    arrays["control_event_t"] = np.array([e[0] for e in ce], dtype=float)
    arrays["control_event_kind"] = np.array([e[1] for e in ce], dtype=str)
    arrays["control_event_cable"] = np.array([e[2] for e in ce], dtype=np.int64)
    arrays["control_event_reason"] = np.array([e[3] for e in ce], dtype=str)
    if robot is not None:
        from cablerobot.model.identity import robot_fingerprint

        arrays["robot_name"] = np.array(str(robot.name))
        arrays["robot_fingerprint"] = np.array(robot_fingerprint(robot))
    # a handle (numpy adds no ".npz" to the name); an interrupt waits for the zip to be complete
    with atomic_path(p) as tmp, deferred_interrupts(), open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    return p


def load_trace_npz(path: str | Path) -> HandlingTrace:
    """Read a trace written by :func:`save_trace_npz`."""
    with np.load(Path(path), allow_pickle=False) as z:
        kw: dict[str, Any] = {k: (z[k] if k in z.files else None) for k in _NPZ_ARRAYS}
        return HandlingTrace(
            controller=str(z["controller"]), pose_names=tuple(str(s) for s in z["pose_names"]),
            wall_time=float(z["wall_time"]), simulated_time=float(z["simulated_time"]),
            exclude=tuple((float(a), float(b)) for a, b in z["exclude"]),
            events={str(n): float(v) for n, v in zip(z["event_names"], z["event_times"], strict=True)},
            control_events=tuple(
                (float(t), str(k), int(c), str(r))
                for t, k, c, r in zip(z["control_event_t"], z["control_event_kind"], z["control_event_cable"],
                                      z["control_event_reason"], strict=True)
            ) if "control_event_t" in z.files else (), **kw)


@dataclass(frozen=True)
class TraceRobot:
    """The robot a handling log records (:func:`trace_robot`).

    Attributes
    ----------
    name : str
        The robot's name when the log was written.
    fingerprint : str
        Its content fingerprint (:func:`cablerobot.model.identity.robot_fingerprint`, 64 hex digits).
    """

    name: str
    fingerprint: str


def trace_robot(path: str | Path) -> TraceRobot | None:
    """The robot a log written by :func:`save_trace_npz` records: name and fingerprint.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    TraceRobot or None
        None for a log without a robot (written before the fingerprint, or without ``robot``).
    """
    with np.load(Path(path), allow_pickle=False) as z:
        if "robot_fingerprint" not in z.files:
            return None
        name = str(z["robot_name"]) if "robot_name" in z.files else ""
        return TraceRobot(name=name, fingerprint=str(z["robot_fingerprint"]))
