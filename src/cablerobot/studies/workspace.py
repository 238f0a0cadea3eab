"""Workspace study and "what preload buys and what it costs".

- :func:`summarize_workspace` condenses a :class:`~cablerobot.analysis.WorkspaceResult`
  (per eta: feasible positions and volume per orientation and for the total
  orientation workspace, the positions feasible at every orientation; margin,
  stiffness and power ranges; LP oracle agreement); :func:`format_workspace_table` prints it;
  :func:`save_workspace_results` writes the grid results (``workspace.npz``,
  plus ``workspace.parquet`` when pyarrow is installed) and ``summary.json``.
- :func:`preload_tradeoff` evaluates stiffness, slack reserve and holding power per eta along
  any sequence of poses (a trajectory); :func:`vertical_path_tradeoff` along the
  path study's vertical path (x = y = 0, z from 0.3 to 2.0 m, no rotation).

Figures are drawn by :mod:`cablerobot.studies.workspace_plots`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from cablerobot.analysis import (
    DEFAULT_TEST_FORCE,
    WorkspaceResult,
    copper_losses,
    mass_matrix,
    natural_frequencies,
    path_energy,
    slack_reserve,
    stiffness_matrix_from_geometry,
    translational_stiffness,
)
from cablerobot.atomic import atomic_path, deferred_interrupts
from cablerobot.kinematics import CableGeometry, cable_geometry
from cablerobot.kinematics.poses import check_poses
from cablerobot.model.robot import Robot
from cablerobot.studies.report_utils import format_number, markdown_table, write_json

__all__ = [
    "DEFAULT_PATH_SPEED",
    "PreloadTradeoff",
    "format_interference_causes",
    "format_workspace_table",
    "interference_causes",
    "orientation_label",
    "output_memory_bytes",
    "preload_tradeoff",
    "save_workspace_results",
    "summarize_workspace",
    "total_orientation_label",
    "vertical_path_poses",
    "vertical_path_tradeoff",
]

#: speed (m/s) at which the vertical path is traversed to turn holding power into energy
DEFAULT_PATH_SPEED = 0.1


def _range(values: np.ndarray, where: np.ndarray | None = None) -> list[float] | None:
    """[min, max] of the finite ``values`` (where ``where``), None if there are none (no temporaries
    of the grid's size beyond the finite mask)."""
    ok = np.isfinite(values) if where is None else (where & np.isfinite(values))
    if not ok.any():
        return None
    return [float(np.min(values, where=ok, initial=np.inf)), float(np.max(values, where=ok, initial=-np.inf))]


def orientation_label(result_or_grid: Any, o: int) -> str:
    """``"orientation 2 (alpha, beta, gamma = 0, 0, 10 deg)"``; 1-based, angles in degrees.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> from cablerobot.analysis import WorkspaceGrid
    >>> g = WorkspaceGrid.from_bounds(load_robot("planar4"), [(0, 0, 1), (0, 0, 1)], [[0.0], [0.5]])
    >>> orientation_label(g, 1)
    'orientation 2 (phi = 28.6 deg)'
    """
    grid = getattr(result_or_grid, "grid", result_or_grid)
    row = grid.orientations[o]
    if row.size == 0:
        return "no rotation (point mass)"
    names = {3: "alpha, beta, gamma", 1: "phi"}.get(row.size, "angles")
    deg = ", ".join(f"{v:.3g}" for v in np.degrees(row) + 0.0)
    return f"orientation {o + 1} ({names} = {deg} deg)"


def total_orientation_label(result_or_grid: Any) -> str:
    """``"total orientation workspace (feasible at all 3 orientations)"``."""
    grid = getattr(result_or_grid, "grid", result_or_grid)
    count = grid.orientations.shape[0]
    if count == 1:
        return "total orientation workspace (the one orientation of the grid)"
    return f"total orientation workspace (feasible at all {count} orientations)"


def summarize_workspace(result: WorkspaceResult) -> dict[str, Any]:
    """Summary of a workspace evaluation (JSON-ready; no NaN).

    Per eta, per orientation of the grid (``per_orientation``) and for the
    *total orientation workspace* (``total_orientation``: positions feasible at
    every orientation of the grid): feasible positions, their fraction and
    volume (feasible grid points times the cell measure, the product of the grid
    steps of the axes with more than one value, in ``m^d``), and the ranges of
    margin, stiffness and power there.

    Workspace kinds (``result.kind``): ``"wrench-set"`` adds the range of the
    capacity margin (``capacity_margin_range``, N, mixed N / N m for spatial robots)
    over the feasible positions, ``"closure"`` that of the closure measure
    (``closure_measure_range``); with the interference condition each entry also
    has ``lost_to_interference`` (positions the kind accepts that interference
    removes) and ``lost_to_interference_fraction`` (of the positions the kind accepts).

    Returns
    -------
    dict
        ``kind``, ``wrench_set`` (vertices or None), ``interference_clearance_m``,
        ``grid``, ``etas``, ``eta_has_effect`` (False for a robot without
        redundancy: one result stands for every eta), ``eta_note``,
        ``payload_mass``, ``f_min``, ``f_max``, ``per_eta`` (list of dicts with
        ``per_orientation`` (list), ``total_orientation`` and the ranges over every
        feasible pose),
        ``oracle_disagreements`` and ``info``.
    """
    grid = result.grid
    cell, dim = grid.cell_measure
    O = grid.orientations.shape[0]
    unit = f"m^{dim}"
    positions = int(np.prod(grid.shape[1:]))

    def ranges(e: int, o: Any, where: np.ndarray) -> dict[str, Any]:
        st = result.stiffness[e][o]
        st_range = _range(st, where)
        disp = None
        if st_range is not None and st_range[1] > 0:
            pos = where & np.isfinite(st) & (st > 0)
            r = _range(st, pos)
            disp = None if r is None else [DEFAULT_TEST_FORCE / r[1], DEFAULT_TEST_FORCE / r[0]]
        return {
            "margin_range_N": _range(result.margin[e][o], where),
            "stiffness_range_N_per_m": st_range,
            "displacement_under_10N_range_m": disp,
            "power_range_W": _range(result.power[e][o], where),
            **kind_ranges(o, where),
        }

    def kind_ranges(o: Any, where: np.ndarray) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if result.capacity_margin is not None:
            out["capacity_margin_range"] = _range(result.capacity_margin[o], where)
        if result.closure_measure is not None:
            out["closure_measure_range"] = _range(result.closure_measure[o], where)
        return out

    def lost(kept: np.ndarray, before: np.ndarray | None) -> dict[str, Any]:
        if before is None:
            return {}
        k0 = int(before.sum())
        gone = k0 - int(kept.sum())
        return {"lost_to_interference": gone, "lost_to_interference_fraction": gone / k0 if k0 else 0.0}

    fwi = result.feasible_without_interference

    per_eta = []
    for e, eta in enumerate(result.etas):
        feas = result.feasible[e]
        per_o = []
        for o in range(O):
            k = int(feas[o].sum())
            per_o.append({
                "orientation_index": o + 1,
                "orientation_rad": grid.orientations[o].tolist(),
                "label": orientation_label(grid, o),
                "feasible_positions": k,
                "positions": positions,
                "feasible_fraction": k / positions,
                "feasible_volume": k * cell,
                "volume_unit": unit,
                **ranges(e, o, feas[o]),
                **lost(feas[o], None if fwi is None else fwi[e][o]),
            })
        total = np.all(feas, axis=0)
        kt = int(total.sum())
        tot = {
            "label": total_orientation_label(grid),
            "orientations": O,
            "feasible_positions": kt,
            "positions": positions,
            "feasible_fraction": kt / positions,
            "feasible_volume": kt * cell,
            "volume_unit": unit,
            **ranges(e, slice(None), np.broadcast_to(total, feas.shape)),
            **lost(total, None if fwi is None else np.all(fwi[e], axis=0)),
        }
        per_eta.append({
            "eta": float(eta),
            "feasible_points": int(feas.sum()),
            "points": int(feas.size),
            "feasible_fraction": float(feas.mean()),
            "per_orientation": per_o,
            "total_orientation": tot,
            "total_orientation_volume": kt * cell,
            "volume_unit": unit,
            **ranges(e, slice(None), feas),  # over every feasible pose of the grid
            **lost(feas, None if fwi is None else fwi[e]),
        })
    note = None
    if not result.eta_has_effect:
        req = result.info.get("etas_requested", result.etas.tolist())
        note = (f"no redundancy (m = n): the force distribution is unique and eta has no effect; "
                f"one result stands for every eta ({', '.join(format_number(v) for v in req)})")
    return {
        "kind": result.kind,
        "wrench_set": None if result.wrench_set is None else result.wrench_set.tolist(),
        "interference_clearance_m": result.info.get("interference_clearance"),
        "grid": {
            "axes": {name: [float(a[0]), float(a[-1]), int(a.size)] for name, a in
                     zip(grid.axis_names, grid.axes, strict=True)},
            "orientations": grid.orientations.tolist(),
            "shape": list(grid.shape),
            "poses": grid.size,
        },
        "etas": result.etas.tolist(),
        "eta_has_effect": result.eta_has_effect,
        "eta_note": note,
        "payload_mass": result.payload_mass,
        "payload_cog": result.payload_cog.tolist(),
        "f_min": result.f_min.tolist(),
        "f_max": result.f_max.tolist(),
        "invalid_kinematics_points": int((~result.valid).sum()),
        "per_eta": per_eta,
        "oracle_disagreements": result.oracle_disagreements,
        "info": dict(result.info),
    }


def format_workspace_table(summary: dict[str, Any]) -> str:
    """Markdown table of a :func:`summarize_workspace` summary: one row per eta and
    orientation, plus a "total orientation workspace" row per eta when the grid has
    several orientations."""
    kind = summary.get("kind", "feasible")
    head = ["eta", "workspace", "feasible positions", "fraction", "volume", "margin N", "stiffness N/m",
            "power W"]
    key = {"wrench-set": "capacity_margin_range", "closure": "closure_measure_range"}.get(kind)
    if key is not None:
        head.append({"wrench-set": "capacity margin", "closure": "closure measure"}[kind])
    lost = summary.get("interference_clearance_m") is not None
    if lost:
        head.append("lost to interference")

    def rng(r: list[float] | None) -> str:
        return "-" if r is None else f"{format_number(r[0])} .. {format_number(r[1])}"

    def eta_text(v: float) -> str:
        return format_number(v) if summary.get("eta_has_effect", True) else "any (m = n)"

    rows = []
    for s in summary["per_eta"]:
        items = list(s["per_orientation"])
        if len(items) > 1:
            items.append(s["total_orientation"])
        for it in items:
            rows.append([
                eta_text(s["eta"]), it["label"], f"{it['feasible_positions']}/{it['positions']}",
                format_number(it["feasible_fraction"]),
                f"{format_number(it['feasible_volume'])} {it['volume_unit']}", rng(it["margin_range_N"]),
                rng(it["stiffness_range_N_per_m"]), rng(it["power_range_W"]),
                *([rng(it.get(key))] if key is not None else []),
                *([f"{it['lost_to_interference']} ({format_number(it['lost_to_interference_fraction'])})"]
                  if lost else []),
            ])
    return markdown_table(head, rows)


#: per-pose arrays of the workspace kinds (written as npz arrays and parquet columns when present)
_KIND_ARRAYS = ("set_feasible", "capacity_margin", "closure", "closure_measure", "interference_free")

#: rows per batch of ``workspace.parquet`` (bounds the memory of writing it)
PARQUET_BATCH_ROWS = 1 << 17


#: at most this many of the poses lost to interference are checked again for :func:`interference_causes`
INTERFERENCE_CAUSE_POSES = 20_000


def interference_causes(result: WorkspaceResult, robot: Robot,
                        max_poses: int = INTERFERENCE_CAUSE_POSES) -> dict[str, Any] | None:
    """Which cables (pairs, platform, obstacles) cost the workspace its points lost to interference.

    The poses that belong to the workspace without the interference condition at some
    eta but interfere (``feasible_without_interference & ~interference_free``) are
    checked again with :func:`~cablerobot.analysis.interference.interference_reasons`;
    above ``max_poses`` an evenly spaced sample of them.

    Returns
    -------
    dict or None
        ``lost_poses``, ``checked_poses`` and ``causes`` (list of ``{"cause", "poses"}``,
        most frequent first, counted over the checked poses); None without the condition.
    """
    from cablerobot.analysis.interference import interference_reasons

    if result.interference_free is None or result.feasible_without_interference is None:
        return None
    lost = np.any(result.feasible_without_interference, axis=0) & ~np.asarray(result.interference_free)
    flat = np.flatnonzero(lost.reshape(-1))
    if flat.size > max_poses:
        flat = flat[np.linspace(0, flat.size - 1, max_poses).round().astype(np.int64)]
    causes: list[tuple[str, int]] = []
    if flat.size:
        causes = interference_reasons(robot, result.grid.poses_at(flat),
                                      clearance=float(result.info.get("interference_clearance") or 0.0))
    return {"lost_poses": int(lost.sum()), "checked_poses": int(flat.size),
            "causes": [{"cause": c, "poses": n} for c, n in causes]}


def format_interference_causes(causes: dict[str, Any], most: int = 5) -> str:
    """One line: ``"lost to interference: 58 poses; most often cable 1 and cable 5 (58), ..."``."""
    if not causes["lost_poses"]:
        return "lost to interference: no pose"
    sample = "" if causes["checked_poses"] == causes["lost_poses"] else \
        f" (causes counted on {causes['checked_poses']:,} of them)"
    top = ", ".join(f"{c['cause']} ({c['poses']:,})" for c in causes["causes"][:most])
    more = len(causes["causes"]) - most
    return (f"lost to interference: {causes['lost_poses']:,} poses{sample}; most often {top}"
            + (f" and {more} more causes" if more > 0 else ""))


def output_memory_bytes(result_or_grid: Any, m: int) -> int:
    """Rough peak of the buffers :func:`save_workspace_results` needs (bytes): one parquet batch
    of up to :data:`PARQUET_BATCH_ROWS` rows (pose, flags, values, ``m`` forces) held about four
    times (numpy columns, the arrow table, encoding and compression)."""
    grid = getattr(result_or_grid, "grid", result_or_grid)
    rows = min(grid.size, PARQUET_BATCH_ROWS)
    cols = len(grid.axes) + grid.orientations.shape[1] + 7 + m
    return 4 * 8 * rows * cols


def save_workspace_results(result: WorkspaceResult, out: str | Path,
                           geometry: dict[str, Any] | None = None,
                           export: Sequence[str] | None = None,
                           interference: dict[str, Any] | None = None) -> list[Path]:
    """Write ``workspace.npz`` (grid-shaped arrays), ``workspace.parquet`` (one row per
    eta, orientation and position; only if pyarrow is installed) and ``summary.json``.

    ``export`` selects the grid files: ``None`` (default) both, else a subset of
    ``("npz", "parquet")`` (empty: ``summary.json`` only, e.g. for a streamed run whose
    arrays are already in ``run/arrays/*.npy``). ``parquet`` without pyarrow is skipped
    unless named explicitly (then ImportError).

    ``workspace.npz`` holds ``feasible`` (per eta and orientation, ``(E, O, *P)``),
    ``total_orientation_feasible`` (``(E, *P)``: positions feasible at every
    orientation), ``margin``, ``stiffness``, ``power``, ``forces`` (float32;
    ``forces[..., i]`` is cable ``i + 1``), the axes, ``orientations``, ``etas``,
    the limits, ``kind`` and the kind's arrays (``set_feasible``,
    ``capacity_margin``, ``wrench_set``; ``closure``, ``closure_measure``;
    ``interference_free``, ``feasible_without_interference``), also as parquet
    columns (but ``wrench_set``). The parquet file has the forces as columns ``f1 .. fm`` (cable 1 .. m)
    and ``orientation`` (1-based); it is written in batches of
    :data:`PARQUET_BATCH_ROWS` rows. ``geometry`` (from
    :func:`cablerobot.studies.workspace_geometry.workspace_geometry`: volumes and
    surfaces) goes into ``summary.json`` as key ``geometry``, ``interference``
    (:func:`interference_causes`) as key ``interference_causes``.

    Returns
    -------
    list of Path
        The files written.
    """
    out = Path(out)
    grid = result.grid
    arrays: dict[str, np.ndarray] = {
        "etas": result.etas, "orientations": grid.orientations, "valid": result.valid,
        "feasible": result.feasible, "total_orientation_feasible": result.total_orientation_feasible,
        "margin": result.margin, "stiffness": result.stiffness, "power": result.power,
        "f_min": result.f_min, "f_max": result.f_max,
        "payload_mass": np.array(result.payload_mass), "payload_cog": result.payload_cog,
        "eta_has_effect": np.array(result.eta_has_effect),
    }
    if result.forces is not None:
        arrays["forces"] = result.forces
    for name, axis in zip(grid.axis_names, grid.axes, strict=True):
        arrays[name] = axis
    if result.oracle is not None:
        arrays["oracle"] = result.oracle
        arrays["oracle_margin"] = result.oracle_margin
    arrays["kind"] = np.array(result.kind)
    for name in (*_KIND_ARRAYS, "feasible_without_interference", "wrench_set"):
        if getattr(result, name) is not None:
            arrays[name] = getattr(result, name)
    wanted = {"npz", "parquet"} if export is None else set(export)
    unknown = wanted - {"npz", "parquet"}
    if unknown:
        raise ValueError(f"export: expected npz and/or parquet, got {', '.join(sorted(unknown))}")
    files: list[Path] = []
    if "npz" in wanted:
        files.append(out / "workspace.npz")
        with atomic_path(files[-1]) as tmp, deferred_interrupts():  # a zip interrupted midway is noise
            np.savez_compressed(tmp, **arrays)
    if "parquet" in wanted:
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError as exc:
            if export is not None:
                raise ImportError("workspace.parquet needs pyarrow: pip install pyarrow") from exc
        else:
            files.append(out / "workspace.parquet")
            with atomic_path(files[-1]) as tmp:
                _write_parquet(result, tmp, pa, pq)
    files.append(out / "summary.json")
    summary = summarize_workspace(result)
    if geometry is not None:
        summary["geometry"] = geometry
    if interference is not None:
        summary["interference_causes"] = interference
    write_json(files[-1], summary)
    return files


def _write_parquet(result: WorkspaceResult, path: Path, pa: Any, pq: Any) -> None:
    grid = result.grid
    P = grid.size
    r = grid.orientations.shape[1]
    names = [*grid.axis_names, *({3: ["alpha", "beta", "gamma"], 1: ["phi"]}.get(r, []))]
    flat = {name: getattr(result, name).reshape(result.etas.size, P)
            for name in ("feasible", "margin", "stiffness", "power")}
    forces = None if result.forces is None else result.forces.reshape(result.etas.size, P, -1)
    valid = result.valid.reshape(P)
    per_pose = {name: getattr(result, name).reshape(P) for name in _KIND_ARRAYS
                if getattr(result, name) is not None}
    fwi = (None if result.feasible_without_interference is None
           else result.feasible_without_interference.reshape(result.etas.size, P))
    writer = None
    try:
        for e, eta in enumerate(result.etas):
            for a in range(0, P, PARQUET_BATCH_ROWS):
                b = min(P, a + PARQUET_BATCH_ROWS)
                poses = grid.flat_poses(a, b)
                cols: dict[str, Any] = {"eta": np.full(b - a, eta)}
                cols["orientation"] = (np.arange(a, b) // (P // grid.shape[0]) + 1).astype(np.int32)
                for j, name in enumerate(names):
                    cols[name] = poses[:, j]
                cols["valid"] = valid[a:b]
                for name, arr in flat.items():
                    cols[name] = arr[e, a:b]
                for name, arr in per_pose.items():
                    cols[name] = arr[a:b]
                if fwi is not None:
                    cols["feasible_without_interference"] = fwi[e, a:b]
                if forces is not None:
                    for i in range(forces.shape[-1]):
                        cols[f"f{i + 1}"] = forces[e, a:b, i]
                table = pa.table(cols)
                if writer is None:
                    writer = pq.ParquetWriter(path, table.schema)
                writer.write_table(table)
    finally:
        if writer is not None:
            writer.close()


@dataclass(frozen=True)
class PreloadTradeoff:
    """Stiffness and holding power per eta along a sequence of poses (``E`` etas, ``k`` poses).

    Attributes
    ----------
    poses : (k, pose_size) ndarray
    etas : (E,) ndarray
    feasible : (E, k) ndarray of bool
    stiffness : (E, k) ndarray, N/m
        Translational stiffness in the worst direction (NaN where infeasible).
    displacement : (E, k) ndarray, m
        Displacement under the test force (default 10 N) in the worst direction
        (NaN where infeasible or unstable).
    lowest_frequency : (E, k) ndarray, Hz
        Lowest natural frequency (NaN where infeasible or not positive definite).
    power : (E, k) ndarray, W
        Holding power (copper losses; NaN where infeasible).
    times : (k,) ndarray or None, s
    energy : (E,) ndarray or None, J
        Holding energy along the path (needs ``times`` and every pose feasible
        for that eta; NaN otherwise).
    axis : (k,) ndarray
        A scalar coordinate for plots (``z`` of the vertical path, or the pose index).
    axis_label : str
    force_reserve : (E, k) ndarray, N
        Slack reserve (:func:`~cablerobot.analysis.slack_reserve`): smallest
        disturbance force, worst direction, that drives a cable to ``f_min``
        (winches held, linear elastic response; NaN where infeasible).
    slack_force_reserve : (E, k) ndarray, N
        The same to zero force (slack).
    payload_reserve : (E, k) ndarray, kg
        Extra payload at ``payload_cog`` that drives a cable to ``f_min``.
    slack_payload_reserve : (E, k) ndarray, kg
        The same to zero force.
    payload_headroom : (E, k) ndarray, kg
        Extra payload that drives a cable to ``f_max``.
    force_headroom : (E, k) ndarray, N
        Smallest disturbance force that drives a cable to ``f_max``.
    payload_mass : (k,) ndarray, kg
        Payload at each pose.
    """

    poses: np.ndarray
    etas: np.ndarray
    feasible: np.ndarray
    stiffness: np.ndarray
    displacement: np.ndarray
    lowest_frequency: np.ndarray
    power: np.ndarray
    times: np.ndarray | None
    energy: np.ndarray | None
    axis: np.ndarray
    axis_label: str
    force_reserve: np.ndarray
    slack_force_reserve: np.ndarray
    payload_reserve: np.ndarray
    slack_payload_reserve: np.ndarray
    payload_headroom: np.ndarray
    force_headroom: np.ndarray
    payload_mass: np.ndarray

    @property
    def usable_payload_reserve(self) -> np.ndarray:
        """(E, k) kg: ``min(payload_reserve, payload_headroom)``, the extra payload before any limit."""
        return np.fmin(self.payload_reserve, self.payload_headroom)


def preload_tradeoff(
    robot: Robot,
    poses: np.ndarray,
    etas: Sequence[float],
    times: np.ndarray | None = None,
    payload_mass: float | np.ndarray = 0.0,
    payload_cog: Sequence[float] | None = None,
    test_force: float = DEFAULT_TEST_FORCE,
    axis: np.ndarray | None = None,
    axis_label: str = "pose index",
) -> PreloadTradeoff:
    """Stiffness, slack reserve and holding power per eta along poses (a path or trajectory).

    Parameters
    ----------
    robot : Robot
    poses : (k, pose_size) array_like
    etas : sequence of float in [0, 1]
    times : (k,) array_like, s, optional
        Sample times, for the energy along the path.
    payload_mass : float or (k,) array_like, kg
        Payload carried at each pose (e.g. an object picked up on the way).
    payload_cog : (3,) array_like, m, optional
        Where the payload hangs, platform coordinates (default the origin);
        the payload reserve is extra mass hung there.
    test_force : float, N
        Test force of the displacement figure.
    axis, axis_label : optional
        Plot coordinate of each pose (default the pose index).

    Returns
    -------
    PreloadTradeoff
    """
    from cablerobot.analysis.workspace import _etas, _payload
    from cablerobot.statics import gravity_wrench, preload_forces

    poses = check_poses(robot, poses)
    if poses.ndim != 2 or poses.shape[0] < 1:
        raise ValueError(f"poses must be a (k, {robot.pose_size}) array with k >= 1, got {poses.shape}")
    if not (np.isfinite(test_force) and test_force > 0):
        raise ValueError(f"test_force must be a positive number of newtons, got {test_force}")
    e = _etas(etas)
    k = poses.shape[0]
    pms = np.asarray(payload_mass, dtype=float)
    if pms.shape not in ((), (k,)):
        raise ValueError(f"payload_mass must be a number or have shape ({k},) like the poses, "
                         f"got {pms.shape}")
    for value in np.unique(pms):
        _payload(float(value), payload_cog)  # checks every mass and the cog
    pc = _payload(0.0, payload_cog)[1]
    pms = np.broadcast_to(pms, (k,)).copy()
    t = None
    if times is not None:
        t = np.asarray(times, dtype=float)
        if t.shape != (k,):
            raise ValueError(f"times must have shape ({k},) like the poses, got {t.shape}")
    geo = cable_geometry(robot, poses)
    w_c = gravity_wrench(robot, poses, payload_mass=pms, payload_cog=pc)
    M = np.empty((k, robot.n, robot.n))
    for value in np.unique(pms):
        sel = pms == value
        M[sel] = mass_matrix(robot, poses[sel], float(value), pc)
    shape = (e.size, k)
    feasible = np.zeros(shape, dtype=bool)
    stiff, disp, freq, power = (np.full(shape, np.nan) for _ in range(4))
    reserves = {name: np.full(shape, np.nan) for name in _RESERVES}
    energy = np.full(e.size, np.nan) if t is not None else None
    for j, eta in enumerate(e):
        res = preload_forces(robot, poses, w_c, float(eta), method="exact")
        feas = np.broadcast_to(np.asarray(res.feasible, dtype=bool), (k,))
        feasible[j] = feas
        f = np.asarray(res.forces, dtype=float).reshape(k, robot.m)
        idx = np.flatnonzero(feas)
        if idx.size == 0:
            continue
        fi = f[idx]
        K = stiffness_matrix_from_geometry(robot, geo, np.where(feas[:, None], f, robot.f_min))[idx]
        kt = translational_stiffness(robot, K)[0]
        stiff[j, idx] = kt
        disp[j, idx] = np.where(kt > 0, test_force / np.where(kt > 0, kt, 1.0), np.nan)
        Ks = 0.5 * (K + np.swapaxes(K, -1, -2))
        pd = np.linalg.eigvalsh(Ks)[:, 0] > 0
        if np.any(pd):
            freq[j, idx[pd]] = natural_frequencies(robot, K[pd], M[idx[pd]])[:, 0]
        power[j, idx] = copper_losses(robot, fi)
        sr = slack_reserve(robot, _take(geo, idx), fi, payload_cog=pc)
        for name, attr in _RESERVES.items():
            reserves[name][j, idx] = getattr(sr, attr)
        if t is not None and feas.all():
            energy[j] = path_energy(power[j], t)
    ax = np.arange(k, dtype=float) if axis is None else np.asarray(axis, dtype=float)
    return PreloadTradeoff(poses, e, feasible, stiff, disp, freq, power, t, energy, ax, axis_label,
                           **reserves, payload_mass=pms)


#: PreloadTradeoff field -> SlackReserve attribute
_RESERVES = {
    "force_reserve": "force_to_f_min",
    "slack_force_reserve": "force_to_slack",
    "payload_reserve": "payload_to_f_min",
    "slack_payload_reserve": "payload_to_slack",
    "payload_headroom": "payload_to_f_max",
    "force_headroom": "force_to_f_max",
}


def _take(geo: CableGeometry, idx: np.ndarray) -> CableGeometry:
    """The poses ``idx`` of a batched geometry."""
    return CableGeometry(*(getattr(geo, f.name)[idx] for f in fields(geo)))


def vertical_path_poses(
    robot: Robot, z_min: float = 0.3, z_max: float = 2.0, count: int = 171
) -> np.ndarray:
    """The path study's vertical path (x = y = 0, no rotation) from ``z_min`` to ``z_max``.

    Returns
    -------
    (count, pose_size) ndarray

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> vertical_path_poses(load_robot("copacabana"), count=3)[:, 2].tolist()
    [0.3, 1.15, 2.0]
    """
    if robot.motion_pattern in ("1R2T", "2T"):
        raise ValueError("a vertical path in z needs a spatial or point-mass robot "
                         "(planar robots move in x-y)")
    if not (np.isfinite(z_min) and np.isfinite(z_max) and z_min < z_max):
        raise ValueError(f"need finite z_min < z_max, got {z_min}, {z_max}")
    if int(count) != count or count < 2:
        raise ValueError(f"count must be an integer >= 2, got {count}")
    poses = np.zeros((int(count), robot.pose_size))
    poses[:, 2] = np.linspace(z_min, z_max, int(count))
    return poses


def vertical_path_tradeoff(
    robot: Robot,
    etas: Sequence[float] = (0.0, 0.25, 0.5, 0.75, 1.0),
    z_min: float = 0.3,
    z_max: float = 2.0,
    count: int = 171,
    speed: float = DEFAULT_PATH_SPEED,
    payload_mass: float = 0.0,
) -> PreloadTradeoff:
    """:func:`preload_tradeoff` along the vertical path, traversed at ``speed`` (m/s) for the energy."""
    if not (np.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be positive (m/s), got {speed}")
    poses = vertical_path_poses(robot, z_min, z_max, count)
    z = poses[:, 2]
    return preload_tradeoff(robot, poses, etas, times=(z - z[0]) / speed, payload_mass=payload_mass,
                            axis=z, axis_label="z (m)")
