"""Files of the handling task: a trace as a CSV table and as a compressed ``.npz`` (and back).

:func:`trace_table` lays a :class:`~cablerobot.studies.handling.HandlingTrace` out one
row per sample; :func:`save_trace_npz` and :func:`load_trace_npz` write it and read it
back.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cablerobot.studies.handling import HandlingTrace

__all__ = [
    "load_trace_npz",
    "save_trace_npz",
    "trace_table",
]


def trace_table(trace: HandlingTrace, every: int = 1) -> tuple[list[str], list[list[Any]]]:
    """The trace as a CSV table, one row per sample (every ``every``-th sample).

    Columns: ``t``, ``<pose>_tar``, ``<pose>_fk``, ``<pose>_true``, ``f{i}_true``,
    ``f{i}_meas``, ``f{i}_tar`` (APC only), ``eta``, ``w0..w{n-1}``, ``feasible`` (APC only),
    cables numbered from 1 as in the paper.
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
    return header, rows


_NPZ_ARRAYS = ("t", "pose_target", "pose_fk", "pose_true", "forces_true", "forces_measured", "forces_target",
               "eta", "wrench_observed", "feasible", "step_times")


def save_trace_npz(path: str | Path, trace: HandlingTrace) -> Path:
    """Write the trace as a compressed ``.npz`` (arrays as in :class:`HandlingTrace`); returns the path."""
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
    with p.open("wb") as fh:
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
