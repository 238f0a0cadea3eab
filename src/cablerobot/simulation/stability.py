"""Highest natural frequency of the plant and the RK4 sub-step it allows.

The plant (:class:`cablerobot.simulation.Plant`) integrates with classical RK4 at a fixed sub-step
``h``. Explicit RK4 is stable for a linear mode ``dx/dt = lambda x`` only while ``h lambda`` lies in
its stability region: up to ``2 sqrt 2 = 2.83`` on the imaginary axis (an undamped oscillator,
``lambda = +- i omega``), ``2.785`` on the negative real axis (a stiff damper, ``lambda ~ -d / m``)
and at least ``2.62`` in every direction of the left half-plane in between. A step derived from a
fixed time (the plant's former 0.5 ms for every robot) therefore diverges on a stiff or light
platform (``plant: state diverged``).

Model of the linearisation (at rest at each given pose, the plant's states of
:mod:`cablerobot.simulation._plant_kernel`):

- generalised coordinates ``q = [dx (n), dphi (m), do (3)]``: the platform displacement in the
  robot's pose entries (world translation and small rotation vector), the motor angles (unless the
  drives are locked) and the hanging payload's position (pendulum mode only);
- stiffness ``K``: the platform on its cables ``A^T diag(k) A + K_g``
  (:func:`cablerobot.analysis.stiffness.stiffness_matrix_from_geometry`, ``k_i = EA_i / l_u,i``),
  the gravity moments of the body's weights about the origin (``-[F]x [rho]x`` for a weight ``F`` at
  ``rho``), the coupling of each cable to its drum ``A^T diag(k c)`` (``c = R_D / i_G``) and the
  drive's own ``k c^2`` plus the velocity loop's integral gain ``ki_velocity`` (the PI loop's
  integral state is ``-ki phi`` up to a constant), the hook rope (axial ``hook_stiffness``,
  transverse ``T / L``) between the hook point and the object;
- mass ``M``: the platform's Newton-Euler mass matrix about its origin with the centre of gravity
  offset (mass, inertia; the payload's while a rigid payload is attached), the motor inertias
  ``J_m``, the hanging object's mass;
- damping ``D``: the cable damping ``d_i`` on the cable's stretch rate (platform and drum side), the
  velocity loop's ``kp_velocity`` on each motor, the guidance friction's slope
  ``c^2 mu f / v_eps``, the hook rope's and the support's damping.

From these: the highest undamped natural frequency ``omega_max = sqrt(max eig(K, M))``
(:func:`scipy.linalg.eigh`; the platform alone with locked drives and each drive alone against a
fixed platform, ``sqrt((k c^2 + ki) / J_m)``, are reported too), the largest damping rate
``max eig(D, M)`` and the largest modulus ``|lambda|`` of the eigenvalues of the damped first-order
system ``[[0, I], [-M^-1 K, -M^-1 D]]`` (what RK4 actually sees: for a mode dominated by its
damper ``|lambda| ~ d / m`` exceeds ``omega``). The stable sub-step is

``h_max = SAFETY / max(omega_max, |lambda|_max)``  with  :data:`SAFETY` ``= 2.0``,

i.e. ``|h lambda| <= 2.0`` for every mode: 0.71 of the limit on the imaginary axis, 0.72 on the real
axis, 0.76 of the smallest radius of the region in the left half-plane. The margin covers what the
linearisation at rest leaves out: motion (gyroscopic terms), changing cable forces, the torque
limit and conditional integration of the drives, the friction's dependence on the stretch, and
poses between the sampled ones (``k_i`` grows as a cable gets shorter).

Checks (tests/test_plant_stability.py): the largest ``|eigenvalue|`` of a finite-difference Jacobian
of the plant's own right-hand side at rest agrees with ``rate`` to ~1e-4 (drives active or locked,
damped or not, centre of gravity offset, friction, hanging payload, light platform), a point mass
on a tetrahedron of cables gives ``sqrt(k / m)`` and the damped roots by hand, and the RK4 limit of
the estimated mode is sharp: 0.95 of it keeps the plant's energy to 1e-5 J, 1.05 of it does not.
Beyond the bound the plant need not blow up to NaN: the slack clamp of the cable forces can hold the
state finite while the forces chatter between 0 and far above their plan, which is why the runner
warns about a sub-step above the bound instead of relying on the divergence error.

The estimate does not ask whether a step is *accurate*: the runner takes at most
:data:`DEFAULT_SUBSTEP` (0.5 ms, two per 1 ms control cycle) even where the bound allows more.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import scipy.linalg

from cablerobot.analysis.stiffness import cable_stiffnesses, stiffness_matrix_from_geometry
from cablerobot.errors import ModelError
from cablerobot.kinematics.inverse import CableGeometry, cable_geometry, structure_matrix_from_geometry
from cablerobot.kinematics.poses import check_poses
from cablerobot.model.robot import Robot

__all__ = [
    "DEFAULT_SUBSTEP",
    "MAX_SUBSTEP",
    "MIN_SUBSTEP",
    "RK4_IMAGINARY_LIMIT",
    "RK4_REAL_LIMIT",
    "SAFETY",
    "OptionsLike",
    "PayloadLike",
    "PlantStability",
    "choose_substep",
    "plant_stability",
]

#: ``|h lambda|`` RK4 is stable up to on the imaginary axis (``2 sqrt 2``)
RK4_IMAGINARY_LIMIT = 2.0 * math.sqrt(2.0)
#: ``|h lambda|`` RK4 is stable up to on the negative real axis
RK4_REAL_LIMIT = 2.785293563405282
#: ``|h lambda|`` the derived sub-step allows for the fastest mode (see the module docstring)
SAFETY = 2.0
#: s, the plant's default and the runner's largest sub-step (accuracy, not stability)
DEFAULT_SUBSTEP = 5e-4
#: s, smallest sub-step :class:`~cablerobot.simulation.PlantOptions` takes (1000 RK4 steps per ms)
MIN_SUBSTEP = 1e-6
#: s, largest sub-step :class:`~cablerobot.simulation.PlantOptions` takes
MAX_SUBSTEP = 1e-3

# the plant's option defaults (PlantOptions; tests/test_plant_stability.py checks they agree)
_OPTION_DEFAULTS = {
    "cable_damping": None,
    "kp_velocity": 0.3,
    "ki_velocity": 30.0,
    "locked_drives": False,
    "friction": 0.0,
    "friction_speed": 0.01,
}


# The plant imports this module (its divergence message): the payload and the options are read
# through these protocols, so that this module needs nothing of the plant's.
class PayloadLike(Protocol):
    """What the estimate reads of a payload (:class:`cablerobot.simulation.Payload` has it all)."""

    mass: float
    hook_point: tuple[float, float, float]
    hook_length: float
    hook_stiffness: float
    hook_damping: float
    swing_damping: float
    inertia: tuple[tuple[float, float, float], ...] | None
    table_damping: float


class OptionsLike(Protocol):
    """What the estimate reads of the plant options (:class:`cablerobot.simulation.PlantOptions`)."""

    cable_damping: float | None
    kp_velocity: float
    ki_velocity: float
    locked_drives: bool
    friction: float
    friction_speed: float


@dataclass(frozen=True)
class PlantStability:
    """The plant's fastest dynamics over a set of poses and the RK4 sub-step they allow.

    Every value is the maximum over the poses (and over the payload detached and attached).

    Attributes
    ----------
    omega_max : float, rad/s
        Highest undamped natural frequency of the coupled system (platform, drives, payload):
        ``sqrt(max eig(K, M))``.
    omega_platform : float, rad/s
        Highest natural frequency of the platform on its cables with the drives held.
    omega_drive : float, rad/s
        Highest natural frequency of one drive against a fixed platform,
        ``sqrt((k_i c_i^2 + ki_velocity) / J_m,i)``, ``c_i = R_D,i / i_G,i`` (0 with locked drives).
    omega_hook : float, rad/s
        Axial frequency ``sqrt(hook_stiffness / mass)`` of a hanging payload on a fixed hook (0
        without one).
    damping_rate : float, 1/s
        Largest damping rate ``max eig(D, M)`` (cable damping, velocity loop, hook and support).
    rate : float, 1/s
        ``max(omega_max, |lambda|_max)``: the largest modulus of the damped linearisation's
        eigenvalues, at least ``omega_max``; what limits the step.
    substep_max : float, s
        ``SAFETY / rate``: the largest stable RK4 sub-step (:data:`SAFETY` = 2.0).
    oscillatory : bool
        True if the fastest mode is an oscillation (``|Im lambda| >= |Re lambda|``), False if it is
        dominated by its damping.
    part : str
        Where the fastest mode lives: ``"platform"``, ``"drives"`` or ``"payload"`` (the block of
        coordinates holding most of its kinetic energy).
    pose : (pose_size,) ndarray
        The pose (robot's convention) where ``rate`` is reached.
    payload_attached : bool
        True if ``rate`` is reached with the payload attached.
    """

    omega_max: float
    omega_platform: float
    omega_drive: float
    omega_hook: float
    damping_rate: float
    rate: float
    substep_max: float
    oscillatory: bool
    part: str
    pose: np.ndarray
    payload_attached: bool

    def cause(self) -> str:
        """The fastest mode in words (no parentheses), for messages.

        E.g. ``highest natural frequency 4699 rad/s, fastest mode 1.096e+05 1/s: platform on its
        cables, damped by the cable damping`` (or ``highest natural frequency 570 rad/s: platform on
        its cables`` when that mode is an oscillation).
        """
        where = {
            "platform": "platform on its cables",
            "drives": "cables against the motor inertia",
            "payload": "payload on its hook rope",
        }[self.part]
        if self.oscillatory:
            return f"highest natural frequency {self.rate:.4g} rad/s: {where}"
        damper = {
            "platform": "the cable damping",
            "drives": "the drives' velocity loop and the cable damping",
            "payload": "the hook rope and the support",
        }[self.part]
        return (
            f"highest natural frequency {self.omega_max:.4g} rad/s, fastest mode {self.rate:.4g} 1/s: "
            f"{where}, damped by {damper}"
        )


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _option(options: OptionsLike | None, name: str) -> float:
    v = _OPTION_DEFAULTS[name] if options is None else getattr(options, name)
    return v  # type: ignore[return-value]


def _body(robot: Robot, payload: PayloadLike | None) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of gravity and inertia (platform coordinates) of the rigid body the plant integrates.

    Same formula as ``Plant._set_body``: a rigid payload (``hook_length = 0``) joins the platform.
    """
    mp = robot.platform_mass
    cp, Ip = np.asarray(robot.platform_cog, dtype=float), np.asarray(robot.platform_inertia, dtype=float)
    if payload is None or payload.hook_length > 0.0:
        return mp, cp, Ip
    co = np.asarray(payload.hook_point, dtype=float)
    Io = np.zeros((3, 3)) if payload.inertia is None else np.asarray(payload.inertia, dtype=float)
    mb = mp + payload.mass
    cb = (mp * cp + payload.mass * co) / mb
    dp, do = cp - cb, co - cb
    eye = np.eye(3)
    Ib = Ip + Io + mp * (dp @ dp * eye - np.outer(dp, dp)) + payload.mass * (do @ do * eye - np.outer(do, do))
    return mb, cb, Ib


def _weights(robot: Robot, payload: PayloadLike | None) -> list[tuple[float, np.ndarray]]:
    """``(mass, point in platform coordinates)`` of every weight the cables carry at rest."""
    out = [(robot.platform_mass, np.asarray(robot.platform_cog, dtype=float))]
    if payload is not None:
        out.append((payload.mass, np.asarray(payload.hook_point, dtype=float)))
    return out


def _rest_forces(robot: Robot, AT: np.ndarray, wc: np.ndarray, eta: float) -> np.ndarray:
    """Minimum-norm correction of ``eta f_max + (1 - eta) f_min`` that holds ``wc`` (negative: 0)."""
    f_ref = eta * robot.f_max + (1.0 - eta) * robot.f_min
    f = f_ref - np.linalg.pinv(AT) @ (AT @ f_ref - wc)
    return np.maximum(f, 0.0)


def _one_pose(
    robot: Robot,
    geo_i: CableGeometry,
    R: np.ndarray,
    forces: np.ndarray | None,
    payload: PayloadLike | None,
    options: OptionsLike | None,
    eta: float,
) -> dict[str, object]:
    """Frequencies, rates and the fastest mode at one pose (``payload`` given: attached).

    ``geo_i`` is the cable geometry at the pose, ``R`` (3, 3) its rotation, ``forces`` (m,) N the
    cable forces at rest (None: derived with ``eta``).
    """
    idx = list(robot.pose_indices)
    n, m = robot.n, robot.m
    g = np.asarray(robot.gravity, dtype=float)
    AT = structure_matrix_from_geometry(robot, geo_i)  # (n, m)
    hanging = payload is not None and payload.hook_length > 0.0
    # weights: their forces F at world points rho (about the platform origin); a hanging object's
    # weight pulls through the rope at the hook, a rigid one's at its centre of gravity (the same point)
    loads = [(mass * g, R @ c) for mass, c in _weights(robot, payload)]
    w6 = np.zeros(6)
    for F, rho in loads:
        w6[:3] += F
        w6[3:] += np.cross(rho, F)
    if forces is None:
        f = _rest_forces(robot, AT, -w6[idx], eta)
    else:
        f = np.maximum(np.asarray(forces, dtype=float), 0.0)
    k = cable_stiffnesses(robot, geo_i.lengths, f)
    Kpp = np.asarray(stiffness_matrix_from_geometry(robot, geo_i, f), dtype=float)
    Kg6 = np.zeros((6, 6))
    for F, rho in loads:
        Kg6[3:, 3:] -= _skew(F) @ _skew(rho)
    Kpp = Kpp + Kg6[np.ix_(idx, idx)]
    # mass matrix of the body about the origin (world), rows/columns of the pose entries
    mb, cb, Ib = _body(robot, payload)
    rho = R @ cb
    Ic = R @ Ib @ R.T
    S = _skew(rho)
    M6 = np.zeros((6, 6))
    M6[:3, :3] = mb * np.eye(3)
    M6[:3, 3:] = -mb * S
    M6[3:, :3] = mb * S
    M6[3:, 3:] = Ic + mb * (rho @ rho * np.eye(3) - np.outer(rho, rho))
    Mpp = M6[np.ix_(idx, idx)]
    if np.linalg.eigvalsh(Mpp).min() <= 0.0:
        raise ModelError(
            f"plant_stability needs a positive definite platform mass matrix: inertia {Ib.tolist()} kg m^2 "
            f"is not positive definite in the robot's rotations ({robot.motion_pattern})"
        )
    cd = _option(options, "cable_damping")
    d = np.asarray(robot.damping, dtype=float) if cd is None else np.full(m, float(cd))
    Dpp = AT @ (d[:, None] * AT.T)
    locked = bool(_option(options, "locked_drives"))
    c = np.asarray(robot.drum_radii, dtype=float) / np.asarray(robot.gear_ratios, dtype=float)
    J = np.asarray(robot.motor_inertias, dtype=float)
    nd = 0 if locked else m
    no = 3 if hanging else 0
    N = n + nd + no
    K = np.zeros((N, N))
    M = np.zeros((N, N))
    D = np.zeros((N, N))
    K[:n, :n], M[:n, :n], D[:n, :n] = Kpp, Mpp, Dpp
    ki, kp = float(_option(options, "ki_velocity")), float(_option(options, "kp_velocity"))
    if not locked:
        s = slice(n, n + m)
        K[:n, s] = AT * (k * c)  # paying out (phi up) slackens: dQ_x/dphi = -A^T k c
        K[s, :n] = K[:n, s].T
        K[s, s] = np.diag(k * c * c + ki)
        D[:n, s] = AT * (d * c)
        D[s, :n] = D[:n, s].T
        mu, veps = float(_option(options, "friction")), float(_option(options, "friction_speed"))
        fric = c * c * mu * f / max(veps, 1e-9) if mu > 0.0 else np.zeros(m)
        D[s, s] = np.diag(d * c * c + kp + fric)
        M[s, s] = np.diag(J)
    if hanging:
        assert payload is not None
        gn = float(np.linalg.norm(g))
        nvec = g / gn if gn > 0.0 else np.array([0.0, 0.0, -1.0])
        T = payload.mass * gn
        dist = payload.hook_length + T / payload.hook_stiffness
        P = np.outer(nvec, nvec)
        Kr = payload.hook_stiffness * P + (T / dist) * (np.eye(3) - P)
        Dr = payload.hook_damping * P + payload.swing_damping * (np.eye(3) - P)
        G6 = np.hstack([np.eye(3), -_skew(R @ np.asarray(payload.hook_point, dtype=float))])
        G = G6[:, idx]
        o = slice(n + nd, N)
        K_hook = np.zeros((N, N))  # the rope's share of K (to tell a rope mode from a cable mode)
        K_hook[:n, :n] = G.T @ Kr @ G
        K_hook[:n, o] = -G.T @ Kr
        K_hook[o, :n] = -Kr @ G
        K_hook[o, o] = Kr
        K += K_hook
        D[:n, :n] += G.T @ Dr @ G
        D[:n, o] = -G.T @ Dr
        D[o, :n] = -Dr @ G
        D[o, o] = Dr + payload.table_damping * np.eye(3)
        M[o, o] = payload.mass * np.eye(3)
    Ks = 0.5 * (K + K.T)
    w2, V = scipy.linalg.eigh(Ks, M)
    w2p = scipy.linalg.eigh(0.5 * (Kpp + Kpp.T), Mpp, eigvals_only=True)
    sig = scipy.linalg.eigh(0.5 * (D + D.T), M, eigvals_only=True)
    Minv = np.linalg.inv(M)
    Asys = np.zeros((2 * N, 2 * N))
    Asys[:N, N:] = np.eye(N)
    Asys[N:, :N] = -Minv @ K
    Asys[N:, N:] = -Minv @ D
    lam, vec = np.linalg.eig(Asys)
    j = int(np.argmax(np.abs(lam)))
    omega_max = float(np.sqrt(max(float(w2[-1]), 0.0)))
    lam_max = float(np.abs(lam[j]))
    if omega_max >= lam_max:  # the undamped frequency is the larger: its mode shape
        q, oscillatory = V[:, -1], True
    else:  # the damped system's fastest eigenvalue: its mode shape (the positions' part)
        q, oscillatory = vec[:N, j], bool(abs(lam[j].imag) >= abs(lam[j].real))
    # where the mode lives: the hook rope if it stores most of the mode's potential energy, else the
    # block (platform, drives, payload) that holds most of its kinetic energy
    blocks = {"platform": slice(0, n), "drives": slice(n, n + nd), "payload": slice(n + nd, N)}
    energy = {
        name: float(np.real(np.conj(q[b]) @ M[b, b] @ q[b])) if b.stop > b.start else -1.0
        for name, b in blocks.items()
    }
    if hanging:
        e_rope = float(np.real(np.conj(q) @ K_hook @ q))
        if e_rope > 0.5 * float(np.real(np.conj(q) @ Ks @ q)):
            energy["payload"] = math.inf
    omega_drive = 0.0 if locked else float(np.sqrt(np.max((k * c * c + ki) / J)))
    return {
        "omega_max": omega_max,
        "omega_platform": float(np.sqrt(max(float(w2p.max()), 0.0))),
        "omega_drive": omega_drive,
        "omega_hook": float(np.sqrt(payload.hook_stiffness / payload.mass)) if hanging else 0.0,  # type: ignore[union-attr]
        "damping_rate": float(max(float(sig.max()), 0.0)),
        "lambda_max": lam_max,
        "oscillatory": oscillatory,
        "part": max(energy, key=lambda kk: energy[kk]),
    }


def plant_stability(
    robot: Robot,
    poses: np.ndarray,
    *,
    payload: PayloadLike | None = None,
    options: OptionsLike | None = None,
    forces: np.ndarray | None = None,
    eta: float = 0.5,
) -> PlantStability:
    """Highest natural frequency of the plant over ``poses`` and the stable RK4 sub-step.

    Parameters
    ----------
    robot : Robot
        The plant's (true) robot; any motion pattern (the plant itself simulates 3R3T robots only).
    poses : (pose_size,) or (N, pose_size) array_like
        Rest poses in the robot's convention (m, rad), e.g. samples of the trajectory.
    payload : Payload, optional
        Evaluated detached and attached (rigid: joins the body; hanging: a pendulum on the hook rope
        carrying its full weight, with the support's ``table_damping`` too, the worst of both).
    options : PlantOptions, optional
        The plant's options (cable damping override, velocity loop gains, locked drives, friction);
        default ``PlantOptions()``.
    forces : (m,) or (N, m) array_like, N, optional
        Cable forces at rest at each pose (geometric stiffness and ``l_u``); default the
        minimum-norm correction of ``eta f_max + (1 - eta) f_min`` that holds the weights (as
        :func:`cablerobot.simulation.static_distribution`, negative forces taken as 0).
    eta : float
        Preload level of the default forces (0..1).

    Returns
    -------
    PlantStability
        The maxima over the poses; ``substep_max = SAFETY / rate`` in s.

    Raises
    ------
    PoseError
        A pose of the wrong size, not finite, or with an invalid cable geometry.
    ModelError
        A platform without a positive mass, an inertia not positive definite in the robot's
        rotations, a motor inertia <= 0, non-finite ``forces``, or an empty pose set.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> st = plant_stability(load_robot("copacabana"), [0.0, 0.0, 1.2, 0.0, 0.0, 0.0])
    >>> round(st.omega_max), round(st.rate), st.part, st.oscillatory  # the velocity loop's kp / J_m
    (565, 846, 'drives', False)
    >>> round(1e3 * st.substep_max, 2)  # ms
    2.36
    """
    P = check_poses(robot, poses)
    if P.ndim == 1:
        P = P[None, :]
    P = P.reshape(-1, robot.pose_size)
    if P.shape[0] == 0:
        raise ModelError("plant_stability needs at least one pose, got none")
    if not robot.platform_mass > 0.0:
        raise ModelError(f"plant_stability needs a positive platform mass, got {robot.platform_mass!r} kg")
    if np.any(np.asarray(robot.motor_inertias) <= 0.0):
        raise ModelError("plant_stability needs positive motor inertias for every cable (the plant does)")
    F = None
    if forces is not None:
        F = np.broadcast_to(np.asarray(forces, dtype=float), (P.shape[0], robot.m))
        if not np.all(np.isfinite(F)):
            raise ModelError(f"`forces` must be finite (N), got {forces!r:.80}")
    geo = cable_geometry(robot, P)
    R_all = np.asarray(geo.rotation).reshape(P.shape[0], 3, 3)
    states: list[PayloadLike | None] = [None] if payload is None else [None, payload]
    best: dict[str, object] | None = None
    best_at = (0, False)
    peaks = dict.fromkeys(("omega_max", "omega_platform", "omega_drive", "omega_hook", "damping_rate"), 0.0)
    for i in range(P.shape[0]):
        geo_i = _geometry_row(geo, i)
        for pl in states:
            r = _one_pose(robot, geo_i, R_all[i], None if F is None else F[i], pl, options, eta)
            for key in peaks:
                peaks[key] = max(peaks[key], float(r[key]))  # type: ignore[arg-type]
            score = max(float(r["omega_max"]), float(r["lambda_max"]))  # type: ignore[arg-type]
            if best is None or score > best["score"]:  # type: ignore[operator]
                best = {**r, "score": score}
                best_at = (i, pl is not None)
    assert best is not None
    rate = float(best["score"])  # type: ignore[arg-type]
    return PlantStability(
        omega_max=peaks["omega_max"],
        omega_platform=peaks["omega_platform"],
        omega_drive=peaks["omega_drive"],
        omega_hook=peaks["omega_hook"],
        damping_rate=peaks["damping_rate"],
        rate=rate,
        substep_max=SAFETY / rate if rate > 0.0 else math.inf,
        oscillatory=bool(best["oscillatory"]),
        part=str(best["part"]),
        pose=P[best_at[0]].copy(),
        payload_attached=best_at[1],
    )


def _geometry_row(geo: CableGeometry, i: int) -> CableGeometry:
    """Pose ``i`` of a batched :class:`~cablerobot.CableGeometry` (a geometry of one pose)."""
    return dataclasses.replace(geo, **{f.name: getattr(geo, f.name)[i] for f in dataclasses.fields(geo)})


def choose_substep(bound: float, control_period: float, cap: float = DEFAULT_SUBSTEP) -> float:
    """The longest sub-step ``control_period / n`` (``n`` a whole number) within ``min(bound, cap)``.

    Parameters
    ----------
    bound : float, s
        Largest stable sub-step (:attr:`PlantStability.substep_max`).
    control_period : float, s
        The plant is advanced by this much per call; it splits it into ``n`` equal sub-steps.
    cap : float, s
        Largest sub-step wanted for accuracy (default :data:`DEFAULT_SUBSTEP`, 0.5 ms).

    Returns
    -------
    float, s

    Raises
    ------
    ModelError
        If the result is below :data:`MIN_SUBSTEP` (the platform is too stiff or too light to
        simulate in reasonable time) or an argument is not a finite positive number.

    Examples
    --------
    >>> choose_substep(3e-3, 1e-3), choose_substep(3.2e-4, 1e-3)
    (0.0005, 0.00025)
    """
    for name, v in (("control_period", control_period), ("cap", cap)):
        if not (math.isfinite(v) and v > 0.0):
            raise ModelError(f"choose_substep: {name} must be a finite number of seconds > 0, got {v!r}")
    if not bound > 0.0:
        raise ModelError(f"choose_substep: bound must be > 0 s, got {bound!r}")
    limit = min(bound, cap, MAX_SUBSTEP)
    n = max(1, math.ceil(control_period / limit - 1e-9))
    h = control_period / n
    if h < MIN_SUBSTEP:
        raise ModelError(
            f"the plant needs sub-steps of {h:.3g} s (stable bound {bound:.3g} s), below the smallest "
            f"allowed {MIN_SUBSTEP:g} s: the platform is too stiff or too light to simulate"
        )
    return h
