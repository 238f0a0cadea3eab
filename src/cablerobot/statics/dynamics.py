"""Inverse dynamics of the platform and cable rates along a motion (issue 21, item 1).

Conventions (see ``docs/motion.md``):

* Pose ``y = [x, y, z, alpha, beta, gamma]`` with ``R = Rz(gamma) Ry(beta) Rx(alpha)``; planar
  ``[x, y, phi]`` (``R = Rz(phi)``), point mass ``[x, y, z]`` / ``[x, y]`` (no rotation). A motion is
  given by the pose rates ``v = dy/dt`` and ``a = d2y/dt2`` (m/s, rad/s of the angles and their
  derivatives), in the robot's reduced coordinates.
* World-frame angular velocity ``omega = E(theta) theta_dot`` (``skew(omega) = R_dot R^T``) with
  ``E = [Rz Ry e_x, Rz e_y, e_z]`` (:func:`cablerobot.kinematics.poses.euler_rate_matrix`) and
  ``omega_dot = E theta_ddot + E_dot theta_dot``.
* Wrench sign as :mod:`cablerobot.statics.wrench`: ``w_c`` is what the cables must exert on the
  platform, ``A^T f = w_c``, world frame, torques about the platform reference point ``r``.

Newton-Euler, per rigid body ``j`` (platform; payload) with mass ``m_j``, centre of gravity ``c_j``
(platform coordinates, ``rho_j = R c_j``) and inertia ``I_j`` about it (platform axes,
``I_j^w = R I_j R^T``)::

    a_j   = a_r + omega_dot x rho_j + omega x (omega x rho_j)       (acceleration of the cog)
    F_j   = m_j a_j
    M_j   = I_j^w omega_dot + omega x (I_j^w omega) + rho_j x F_j  (about r)
    w_c   = sum_j [F_j; M_j] - w_gravity - w_applied

i.e. ``w_c = dynamic part + gravity_wrench(...)``: at zero velocity and acceleration ``w_c`` is
exactly :func:`cablerobot.gravity_wrench`. Planar and point-mass robots keep the wrench components
of their pattern (``robot.pose_indices``: ``[fx, fy, mz]``, ``[fx, fy, fz]``, ``[fx, fy]``); their
motion is embedded in 3-D as their poses are (:func:`cablerobot.kinematics.poses.full_poses`).

Cable rates: ``l_dot = -A t`` with the twist ``t = [r_dot; omega]`` reduced to the pattern
(``A^T`` the structure matrix); ``l_ddot = -u . a_p - u_dot . v_p`` per cable with the anchor's
velocity ``v_p = r_dot + omega x R b``, acceleration
``a_p = a_r + omega_dot x R b + omega x (omega x R b)`` and, for the pulley model,
``u_dot = (I - u u^T)(gamma_dot z_A x (C - a) - v_p) / l_f`` (the leaving point ``C`` turns with the
swivel angle ``gamma`` about the swivel axis ``z_A``; its motion along the pulley rim is along ``u``
and drops out); standard model: ``C = a``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from cablerobot.kinematics.inverse import KinematicsModel, cable_geometry, structure_matrix_from_geometry
from cablerobot.kinematics.poses import euler_rate_matrix, full_poses, rotation_matrix
from cablerobot.model.robot import Robot
from cablerobot.statics.wrench import gravity_wrench

__all__ = [
    "PathDynamics",
    "angular_acceleration",
    "angular_velocity",
    "cable_accelerations",
    "cable_velocities",
    "dynamic_wrench",
    "euler_rate_matrix_dot",
    "path_dynamics",
]


def _rates(robot: Robot, rates: np.ndarray, name: str) -> np.ndarray:
    """Pose rates ``(..., pose_size)`` (finite) embedded into ``(..., 6)`` like :func:`full_poses`."""
    arr = np.asarray(rates, dtype=float)
    k = robot.pose_size
    if arr.ndim == 0 or arr.shape[-1] != k:
        raise ValueError(f"Expected `{name}` with shape (..., {k}) for robot {robot.name!r}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` has non-finite values")
    if robot.motion_pattern == "3R3T":
        return arr
    out = np.zeros((*arr.shape[:-1], 6))
    out[..., list(robot.pose_indices)] = arr
    return out


def euler_rate_matrix_dot(angles: np.ndarray, angle_rates: np.ndarray) -> np.ndarray:
    """Time derivative ``E_dot`` of :func:`~cablerobot.kinematics.poses.euler_rate_matrix`.

    Parameters
    ----------
    angles : (..., 3) array_like, rad
        ``[alpha, beta, gamma]`` (``R = Rz(gamma) Ry(beta) Rx(alpha)``).
    angle_rates : (..., 3) array_like, rad/s

    Returns
    -------
    (..., 3, 3) ndarray, 1/s
        ``dE/dt = dE/dbeta beta_dot + dE/dgamma gamma_dot`` (``E`` does not depend on alpha).
    """
    angles = np.asarray(angles, dtype=float)
    rates = np.asarray(angle_rates, dtype=float)
    b, c = angles[..., 1], angles[..., 2]
    bd, cd = rates[..., 1], rates[..., 2]
    cb, sb, cc, sc = np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    shape = np.broadcast_shapes(angles.shape[:-1], rates.shape[:-1])
    Ed = np.zeros((*shape, 3, 3))
    Ed[..., 0, 0] = -sc * cb * cd - cc * sb * bd
    Ed[..., 1, 0] = cc * cb * cd - sc * sb * bd
    Ed[..., 2, 0] = -cb * bd
    Ed[..., 0, 1] = -cc * cd
    Ed[..., 1, 1] = -sc * cd
    return Ed


def _omega(poses6: np.ndarray, v6: np.ndarray) -> np.ndarray:
    return np.einsum("...ij,...j->...i", euler_rate_matrix(poses6[..., 3:]), v6[..., 3:])


def _omega_dot(poses6: np.ndarray, v6: np.ndarray, a6: np.ndarray) -> np.ndarray:
    E = euler_rate_matrix(poses6[..., 3:])
    Ed = euler_rate_matrix_dot(poses6[..., 3:], v6[..., 3:])
    return np.einsum("...ij,...j->...i", E, a6[..., 3:]) + np.einsum("...ij,...j->...i", Ed, v6[..., 3:])


def _embed(robot: Robot | None, poses: np.ndarray, rates: list[tuple[np.ndarray, str]]) -> list[np.ndarray]:
    """Poses and rates as ``(..., 6)`` arrays (``robot`` None: spatial poses as given)."""
    if robot is not None:
        return [full_poses(robot, poses)] + [_rates(robot, r, name) for r, name in rates]
    out = []
    for arr, name in [(poses, "poses"), *rates]:
        a = np.asarray(arr, dtype=float)
        if a.ndim == 0 or a.shape[-1] != 6 or not np.all(np.isfinite(a)):
            raise ValueError(f"Expected finite `{name}` with shape (..., 6) (spatial poses), got {a.shape}")
        out.append(a)
    return out


def angular_velocity(poses: np.ndarray, pose_rates: np.ndarray, robot: Robot | None = None) -> np.ndarray:
    """World-frame angular velocity of the platform from the pose rates.

    ``omega = E(theta) theta_dot``, ``E = [Rz Ry e_x, Rz e_y, e_z]``, so that
    ``skew(omega) = R_dot R^T`` for ``R = Rz(gamma) Ry(beta) Rx(alpha)``. Planar robots:
    ``omega = [0, 0, phi_dot]``; point-mass robots: zero.

    Parameters
    ----------
    poses : (..., 6) or (..., robot.pose_size) array_like
        Poses (m, rad): spatial ``[x, y, z, alpha, beta, gamma]``, or the robot's convention if
        ``robot`` is given.
    pose_rates : same shape as ``poses``
        ``dy/dt`` (m/s, rad/s).
    robot : Robot, optional
        Read ``poses`` and ``pose_rates`` in this robot's reduced coordinates.

    Returns
    -------
    (..., 3) ndarray, rad/s

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> angular_velocity([0.1, 0.0, 0.3], [0.0, 0.0, 2.0], robot=load_robot("planar4")).tolist()
    [0.0, 0.0, 2.0]
    >>> angular_velocity([0, 0, 0, 0, 0, 0.0], [0, 0, 0, 1.0, 0, 0]).tolist()
    [1.0, 0.0, 0.0]
    """
    p6, v6 = _embed(robot, poses, [(pose_rates, "pose_rates")])
    return _omega(p6, v6) + 0.0


def angular_acceleration(
    poses: np.ndarray, pose_rates: np.ndarray, pose_accels: np.ndarray, robot: Robot | None = None
) -> np.ndarray:
    """World-frame angular acceleration ``omega_dot = E theta_ddot + E_dot theta_dot``.

    Parameters
    ----------
    poses, pose_rates, pose_accels : (..., 6) or (..., robot.pose_size) array_like
        ``y`` (m, rad), ``dy/dt`` (m/s, rad/s), ``d2y/dt2`` (m/s^2, rad/s^2); spatial, or in the
        robot's convention if ``robot`` is given.
    robot : Robot, optional

    Returns
    -------
    (..., 3) ndarray, rad/s^2
    """
    p6, v6, a6 = _embed(robot, poses, [(pose_rates, "pose_rates"), (pose_accels, "pose_accels")])
    return _omega_dot(p6, v6, a6) + 0.0


def _bodies(
    robot: Robot, payload_mass: float, payload_cog: np.ndarray | None, payload_inertia: np.ndarray | None
) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """``[(mass, cog (3,), inertia (3, 3))]``: the platform and (if its mass is > 0) the payload."""
    mass = float(payload_mass)
    if not (np.isfinite(mass) and mass >= 0.0):
        raise ValueError(f"payload_mass must be finite and >= 0 kg, got {payload_mass!r}")
    bodies = [(robot.platform_mass, np.asarray(robot.platform_cog, float),
               np.asarray(robot.platform_inertia, float))]
    cog = np.asarray(robot.platform_cog if payload_cog is None else payload_cog, dtype=float)
    if cog.shape != (3,) or not np.all(np.isfinite(cog)):
        raise ValueError(f"Expected finite `payload_cog` with shape (3,), got {cog.shape}")
    inertia = np.zeros((3, 3)) if payload_inertia is None else np.asarray(payload_inertia, dtype=float)
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        raise ValueError(f"Expected finite `payload_inertia` with shape (3, 3), got {inertia.shape}")
    if mass > 0.0 or np.any(inertia != 0.0):
        bodies.append((mass, cog, inertia))
    return bodies


def _inertial_wrench6(
    poses6: np.ndarray, v6: np.ndarray, a6: np.ndarray, bodies: list[tuple[float, np.ndarray, np.ndarray]]
) -> np.ndarray:
    """``sum_j [m_j a_j; I_j^w omega_dot + omega x I_j^w omega + rho_j x m_j a_j]`` (..., 6)."""
    R = rotation_matrix(poses6[..., 3:])
    w = _omega(poses6, v6)
    wd = _omega_dot(poses6, v6, a6)
    ar = a6[..., :3]
    F = np.zeros(np.broadcast_shapes(ar.shape, w.shape))
    M = np.zeros_like(F)
    for mass, cog, inertia in bodies:
        rho = np.einsum("...ij,j->...i", R, cog)
        acc = ar + np.cross(wd, rho) + np.cross(w, np.cross(w, rho))
        Fj = mass * acc
        Iw = np.einsum("...ij,jk,...lk->...il", R, inertia, R)
        M = M + np.einsum("...ij,...j->...i", Iw, wd) + np.cross(w, np.einsum("...ij,...j->...i", Iw, w))
        M = M + np.cross(rho, Fj)
        F = F + Fj
    return np.concatenate([F, M], axis=-1)


def dynamic_wrench(
    robot: Robot,
    poses: np.ndarray,
    velocities: np.ndarray,
    accelerations: np.ndarray,
    *,
    payload_mass: float = 0.0,
    payload_cog: np.ndarray | None = None,
    payload_inertia: np.ndarray | None = None,
    applied: np.ndarray | None = None,
) -> np.ndarray:
    """Wrench ``w_c`` the cables must exert so that the platform follows a motion.

    ``w_c = sum_j [F_j; M_j] - w_gravity - w_applied`` (Newton-Euler of the platform and an
    attached payload about the platform reference point, see the module docstring), in the sign
    convention of :func:`cablerobot.gravity_wrench` (``A^T f = w_c``); at zero velocity and
    acceleration it equals ``gravity_wrench(robot, poses, payload_mass, payload_cog, applied)``.

    Parameters
    ----------
    robot : Robot
    poses : (..., robot.pose_size) array_like
        Poses ``y`` (m, rad).
    velocities, accelerations : (..., robot.pose_size) array_like
        ``dy/dt`` (m/s, rad/s) and ``d2y/dt2`` (m/s^2, rad/s^2) of the pose coordinates (Euler-angle
        rates, not the angular velocity); broadcast against ``poses``.
    payload_mass : float, kg
        Mass of a rigidly attached payload (>= 0).
    payload_cog : (3,) array_like, m, optional
        Its centre of gravity in platform coordinates; default the platform's.
    payload_inertia : (3, 3) array_like, kg m^2, optional
        Its inertia about its own centre of gravity, platform axes; default zero (point mass).
    applied : (..., robot.n) array_like, optional
        Wrench the environment applies to the platform (world frame, about ``r``; N, N m).

    Returns
    -------
    (..., robot.n) ndarray
        ``w_c`` (N, N m) in the robot's reduced wrench coordinates.

    Raises
    ------
    PoseError
        Invalid poses.
    ValueError
        Wrong shapes, non-finite rates, negative payload mass.

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> dynamic_wrench(robot, [0, 0, 1, 0, 0, 0], [0.0] * 6, [0, 0, 1.0, 0, 0, 0]).round(3).tolist()
    [0.0, 0.0, 150.259, 0.0, 0.0, 0.0]
    """
    p6 = full_poses(robot, poses)
    v6 = _rates(robot, velocities, "velocities")
    a6 = _rates(robot, accelerations, "accelerations")
    bodies = _bodies(robot, payload_mass, payload_cog, payload_inertia)
    w6 = _inertial_wrench6(p6, v6, a6, bodies)
    static = gravity_wrench(robot, poses, payload_mass, payload_cog, applied)
    return w6[..., list(robot.pose_indices)] + static + 0.0


class PathDynamics(NamedTuple):
    """Coefficients of ``w_c = m s_ddot + c s_dot^2 + g`` along a path ``y(s)`` (batch shape ``...``).

    Attributes
    ----------
    m, c, g : (..., robot.n) ndarray
        N s^2 (per unit of ``s``), N s^2 and N (N m for torques). ``g`` is the static wrench
        (gravity and the applied wrench, :func:`cablerobot.gravity_wrench`).
    """

    m: np.ndarray
    c: np.ndarray
    g: np.ndarray


def path_dynamics(
    robot: Robot,
    poses: np.ndarray,
    dposes_ds: np.ndarray,
    d2poses_ds2: np.ndarray,
    *,
    payload_mass: float = 0.0,
    payload_cog: np.ndarray | None = None,
    payload_inertia: np.ndarray | None = None,
    applied: np.ndarray | None = None,
) -> PathDynamics:
    """Split the dynamic wrench along a path ``y(s)`` into ``w_c = m s_ddot + c s_dot^2 + g``.

    With ``v = y' s_dot`` and ``a = y' s_ddot + y'' s_dot^2`` the inertial wrench is linear in the
    acceleration and quadratic in the velocity, so ``m = W(y, 0, y')``, ``c = W(y, y', y'')`` and
    ``g = W(y, 0, 0)`` (``W`` the inertial part of :func:`dynamic_wrench`, ``g`` its static part).

    Parameters
    ----------
    robot : Robot
    poses, dposes_ds, d2poses_ds2 : (..., robot.pose_size) array_like
        ``y(s)``, ``dy/ds`` and ``d2y/ds2`` at the path points (m, rad per unit of ``s``).
    payload_mass, payload_cog, payload_inertia, applied
        As :func:`dynamic_wrench`.

    Returns
    -------
    PathDynamics

    Examples
    --------
    >>> import numpy as np
    >>> from cablerobot import load_robot
    >>> robot = load_robot("copacabana")
    >>> y, dy, ddy = np.array([0, 0, 1.0, 0, 0, 0]), np.array([0, 0, 2.0, 0, 0, 0]), np.zeros(6)
    >>> pd = path_dynamics(robot, y, dy, ddy)
    >>> bool(np.allclose(pd.m * 0.5 + pd.c * 4.0 + pd.g, dynamic_wrench(robot, y, dy * 2.0, dy * 0.5)))
    True
    """
    p6 = full_poses(robot, poses)
    d1 = _rates(robot, dposes_ds, "dposes_ds")
    d2 = _rates(robot, d2poses_ds2, "d2poses_ds2")
    bodies = _bodies(robot, payload_mass, payload_cog, payload_inertia)
    idx = list(robot.pose_indices)
    zero = np.zeros(np.broadcast_shapes(p6.shape, d1.shape))
    m = _inertial_wrench6(p6, zero, d1, bodies)[..., idx]
    c = _inertial_wrench6(p6, d1, d2, bodies)[..., idx]
    g = np.broadcast_to(gravity_wrench(robot, poses, payload_mass, payload_cog, applied), m.shape)
    return PathDynamics(m + 0.0, c + 0.0, np.array(g) + 0.0)


def _twist(p6: np.ndarray, v6: np.ndarray) -> np.ndarray:
    """``[r_dot; omega]`` (..., 6)."""
    return np.concatenate(np.broadcast_arrays(v6[..., :3], _omega(p6, v6)), axis=-1)


def cable_velocities(
    robot: Robot, poses: np.ndarray, velocities: np.ndarray, model: KinematicsModel = "pulley"
) -> np.ndarray:
    """Cable length rates ``l_dot = -A t`` (``t = [r_dot; omega]`` in the pattern's coordinates).

    Parameters
    ----------
    robot : Robot
    poses, velocities : (..., robot.pose_size) array_like
        ``y`` (m, rad) and ``dy/dt`` (m/s, rad/s).
    model : {"pulley", "standard"}

    Returns
    -------
    (..., m) ndarray, m/s
        Positive: the cable gets longer (pays out).

    Examples
    --------
    >>> from cablerobot import load_robot
    >>> robot = load_robot("pointmass4")
    >>> cable_velocities(robot, [0, 0, 1.0], [0, 0, 0]).tolist()
    [0.0, 0.0, 0.0, 0.0]
    """
    p6 = full_poses(robot, poses)
    v6 = _rates(robot, velocities, "velocities")
    geo = cable_geometry(robot, poses, model)
    AT = structure_matrix_from_geometry(robot, geo)
    t = _twist(p6, v6)[..., list(robot.pose_indices)]
    return -np.einsum("...nm,...n->...m", AT, t) + 0.0


def cable_accelerations(
    robot: Robot,
    poses: np.ndarray,
    velocities: np.ndarray,
    accelerations: np.ndarray,
    model: KinematicsModel = "pulley",
) -> np.ndarray:
    """Second derivative of the cable lengths along a motion (closed form).

    ``l_ddot = -u . a_p - u_dot . v_p`` per cable (see the module docstring for ``a_p``, ``v_p``
    and ``u_dot``, which includes the pulley's swivel).

    Parameters
    ----------
    robot : Robot
    poses, velocities, accelerations : (..., robot.pose_size) array_like
        ``y`` (m, rad), ``dy/dt`` (m/s, rad/s), ``d2y/dt2`` (m/s^2, rad/s^2).
    model : {"pulley", "standard"}

    Returns
    -------
    (..., m) ndarray, m/s^2
    """
    p6 = full_poses(robot, poses)
    v6 = _rates(robot, velocities, "velocities")
    a6 = _rates(robot, accelerations, "accelerations")
    geo = cable_geometry(robot, poses, model)
    w = _omega(p6, v6)[..., None, :]
    wd = _omega_dot(p6, v6, a6)[..., None, :]
    rb, u = geo.rb, geo.unit_vectors
    vp = v6[..., None, :3] + np.cross(w, rb)
    ap = a6[..., None, :3] + np.cross(wd, rb) + np.cross(w, np.cross(w, rb))
    q = vp  # relative velocity of the leaving point with respect to the anchor: w_sw - v_p
    if model == "pulley" and robot.has_pulleys:
        RA = robot.pulley_rotations  # (m, 3, 3), column 2 the swivel axis
        local = np.einsum("mji,...mj->...mi", RA, geo.platform_points - robot.frame_anchors)
        vloc = np.einsum("mji,...mj->...mi", RA, vp)
        rho2 = local[..., 0] ** 2 + local[..., 1] ** 2
        has = robot.pulley_radii > 0.0
        gdot = np.where(has, (local[..., 0] * vloc[..., 1] - local[..., 1] * vloc[..., 0])
                        / np.where(has, rho2, 1.0), 0.0)
        zA = RA[:, :, 2]
        wsw = gdot[..., None] * np.cross(zA, geo.leaving_points - robot.frame_anchors)
        q = vp - wsw
    qperp = q - np.sum(q * u, axis=-1, keepdims=True) * u
    udot = -qperp / geo.free_lengths[..., None]
    return -np.sum(u * ap, axis=-1) - np.sum(udot * vp, axis=-1) + 0.0
