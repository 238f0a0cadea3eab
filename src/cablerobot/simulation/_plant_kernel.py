"""Right-hand side and RK4 stepper of the plant: the readable numpy reference.

The compiled implementation is ``core_c/cr_sim.c`` (``cr_sim_evaluate``, ``cr_sim_rk4_advance``),
used by :class:`cablerobot.simulation.Plant` whenever the C core is available; this module is the
reference it is tested against and the fallback without a compiler (vectorised over the cables,
no numba). Both follow the same formulas in the same order of operations.

State vector ``x`` (length ``19 + 3 m``), all world frame, SI units:

==================  =====================================================
``x[0:3]``          position ``r`` of the platform frame origin
``x[3:7]``          unit quaternion ``(w, x, y, z)`` of the orientation
``x[7:10]``         velocity of the origin
``x[10:13]``        angular velocity (world frame)
``x[13:13+m]``      motor angles ``phi`` (rad, grow when paying out)
``x[13+m:13+2m]``   motor speeds (rad/s)
``x[13+2m:13+3m]``  integral state of the drives' PI velocity loops (N m)
``x[-6:-3]``        position of the hanging object (pendulum mode)
``x[-3:]``          velocity of the hanging object
==================  =====================================================

Per-cable parameters ``cp`` (m, 15): ``a`` (3), ``b`` (3), ``r_p``, ``R_D``,
``i_G``, ``l_0``, ``EA``, ``d``, ``J_m``, ``tau_max``, ``omega_max``. Scalars ``sp`` (see
:data:`SP` for the index of each entry). Pulley frames ``RA`` (m, 3, 3).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["N_SP", "SP", "evaluate", "kernels", "pulley_geometry", "rk4_advance", "work_doubles", "workspace"]

#: index of each scalar parameter in ``sp``
SP = {
    "m_body": 0,  # mass of the rigid body integrated (platform, + object in rigid mode)
    "c_body": 1,  # 3: its centre of gravity, platform coordinates
    "I_body": 4,  # 9: its inertia about that centre, platform coordinates (row major)
    "gravity": 13,  # 3
    "m_obj": 16,
    "hook_length": 17,
    "hook_stiffness": 18,
    "hook_damping": 19,
    "swing_damping": 20,
    "hook_point": 21,  # 3: platform coordinates
    "mode": 24,  # 0 no object, 1 rigid object, 2 pendulum
    "kp_velocity": 25,
    "ki_velocity": 26,
    "locked": 27,  # 1: drives locked (motor angles fixed)
    "friction": 28,  # relative cable guidance friction
    "friction_speed": 29,  # m/s, tanh regularisation speed
    "c_obj": 30,  # 3: object cog in platform coordinates (rigid mode)
    "table_damping": 33,  # N s/m, table holding the object while it is not fully lifted
    "m_platform": 34,
    "c_platform": 35,  # 3
}
N_SP = 38


def work_doubles(m: int) -> int:
    """Doubles of work memory of the compiled kernels (``cr_sim_work_size(m) / 8``)."""
    return 9 + 7 * m + 5 * (19 + 3 * m)


def _quat_matrix(q) -> list[list[float]]:
    """Rotation matrix (nested lists) of the unit quaternion ``q = (w, x, y, z)``."""
    w, x, y, z = q
    return [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]


def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


def _rot(R, v) -> tuple[float, float, float]:
    """``R v`` with the sums in the order of the C port (``R`` nested lists or (3, 3))."""
    return (
        R[0][0] * v[0] + R[0][1] * v[1] + R[0][2] * v[2],
        R[1][0] * v[0] + R[1][1] * v[1] + R[1][2] * v[2],
        R[2][0] * v[0] + R[2][1] * v[1] + R[2][2] * v[2],
    )


def _rrt(R, B) -> list[list[float]]:
    """``R B R^T`` (nested lists), each product summed in the order of the C port."""
    RB = [[R[i][0] * B[0][j] + R[i][1] * B[1][j] + R[i][2] * B[2][j] for j in range(3)] for i in range(3)]
    return [
        [RB[i][0] * R[j][0] + RB[i][1] * R[j][1] + RB[i][2] * R[j][2] for j in range(3)] for i in range(3)
    ]


def _inv3(b) -> tuple[list[float], list[float], list[float]]:
    """Inverse of the 3x3 matrix ``b`` (9 entries, row major) by cofactors (as the C port)."""
    C = [
        b[4] * b[8] - b[5] * b[7], b[2] * b[7] - b[1] * b[8], b[1] * b[5] - b[2] * b[4],
        b[5] * b[6] - b[3] * b[8], b[0] * b[8] - b[2] * b[6], b[2] * b[3] - b[0] * b[5],
        b[3] * b[7] - b[4] * b[6], b[1] * b[6] - b[0] * b[7], b[0] * b[4] - b[1] * b[3],
    ]  # fmt: skip
    det = b[0] * C[0] + b[1] * C[3] + b[2] * C[6]
    C = [c / det for c in C]
    return C[0:3], C[3:6], C[6:9]


def pulley_geometry(
    r: np.ndarray, R: np.ndarray, a: np.ndarray, b: np.ndarray, RA: np.ndarray, rp: np.ndarray
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """Cable lengths, unit vectors and rotated platform anchors at one pose, all cables at once.

    Same formulas as :func:`cablerobot.control._kernels.pulley_geometry` (DESIGN.md 3.1).

    Parameters
    ----------
    r : (3,) m
        Position of the platform origin.
    R : (3, 3)
        Orientation of the platform.
    a, b : (m, 3) m
        Frame and platform anchors (rows may be strided views).
    RA : (m, 3, 3)
        Pulley frames.
    rp : (m,) m
        Pulley radii (``<= 0``: standard model for that cable).

    Returns
    -------
    bad : int
        -1 if every cable is valid, else the row of the first invalid one (platform anchor inside
        its pulley, on its swivel axis, or at the anchor of a standard cable).
    l : (m,) m
        Cable lengths (1 for an invalid cable).
    u : (3, m)
        Unit vectors platform -> leaving point, one column per cable (``(0, 0, 1)`` if invalid).
    rb : (3, m) m
        ``R b_i``, one column per cable.
    """
    rb = np.empty((3, a.shape[0]))
    for j in range(3):
        rb[j] = R[j][0] * b[:, 0] + R[j][1] * b[:, 1] + R[j][2] * b[:, 2]
    px = r[0] + rb[0]
    py = r[1] + rb[1]
    pz = r[2] + rb[2]
    dx = px - a[:, 0]
    dy = py - a[:, 1]
    dz = pz - a[:, 2]
    vx = RA[:, 0, 0] * dx + RA[:, 1, 0] * dy + RA[:, 2, 0] * dz
    vy = RA[:, 0, 1] * dx + RA[:, 1, 1] * dy + RA[:, 2, 1] * dz
    vz = RA[:, 0, 2] * dx + RA[:, 1, 2] * dy + RA[:, 2, 2] * dz
    rho = np.sqrt(vx * vx + vy * vy)
    rmr = rho - rp
    BM = np.sqrt(rmr * rmr + vz * vz)
    std = rp <= 0.0
    invalid = ~std & ((rho < 1e-12) | (BM <= rp))
    if std.any():
        ln = np.sqrt(dx * dx + dy * dy + dz * dz)
        invalid |= std & (ln <= 0.0)
    bad = int(np.argmax(invalid)) if invalid.any() else -1
    with np.errstate(all="ignore") if bad >= 0 or std.any() else _NO_ERRSTATE:
        cg = vx / rho
        sg = vy / rho
        lf = np.sqrt(BM * BM - rp * rp)
        c1 = lf / BM
        s1 = rp / BM
        c2 = vz / BM
        s2 = rmr / BM
        cb = c1 * c2 - s1 * s2
        sb = s1 * c2 + c1 * s2
        beta = np.arctan2(sb, cb)
        beta = np.where(beta < 0.0, beta + 2.0 * math.pi, beta)
        l = lf + rp * beta
        loc_r = rp * (1.0 - cb)
        lx = cg * loc_r
        ly = sg * loc_r
        lz = rp * sb
        u = np.empty((3, a.shape[0]))
        p = (px, py, pz)
        for j in range(3):
            Cj = a[:, j] + RA[:, j, 0] * lx + RA[:, j, 1] * ly + RA[:, j, 2] * lz
            u[j] = (Cj - p[j]) / lf
        if std.any():
            ln = np.where(ln <= 0.0, 1.0, ln)
            l = np.where(std, ln, l)
            u[0] = np.where(std, -dx / ln, u[0])
            u[1] = np.where(std, -dy / ln, u[1])
            u[2] = np.where(std, -dz / ln, u[2])
    if bad >= 0:
        inv = invalid & ~std
        l = np.where(inv, 1.0, l)
        u[0] = np.where(inv, 0.0, u[0])
        u[1] = np.where(inv, 0.0, u[1])
        u[2] = np.where(inv, 1.0, u[2])
    return bad, l, u, rb


class _NoErrstate:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> None:
        return None


_NO_ERRSTATE = _NoErrstate()


def _seqsum(v: np.ndarray) -> np.ndarray:
    """Sum over the last axis from the first entry on, in order (as the C loop accumulates)."""
    return np.cumsum(v, axis=-1)[..., -1]


def evaluate(x, omc, s_load, jam, cp, RA, sp, dx, f_plat, f_winch, tau, ldot, ws=None) -> int:
    """Right-hand side ``dx = f(x)`` and the cable forces at state ``x``.

    Parameters
    ----------
    x : (19 + 3m,) ndarray
        State (see the module docstring).
    omc : (m,) ndarray, rad/s
        Motor speed commands (used as given).
    s_load : float
        Share in [0, 1] of the object's weight carried by the hook.
    jam : (3,) ndarray, N
        Extra force on the object / hook (world).
    cp : (m, 15) ndarray
        Per-cable parameters.
    RA : (m, 3, 3) ndarray
        Pulley frames.
    sp : (38,) ndarray
        Scalar parameters (:data:`SP`).
    dx : (19 + 3m,) ndarray
        Out: the time derivative of ``x``.
    f_plat, f_winch, tau, ldot : (m,) ndarray
        Out: force at the platform (N), at the winch after guidance friction (N), motor torque
        (N m) and geometric length rate (m/s).
    ws : object, optional
        Work space of :func:`workspace` (unused by this reference; the compiled kernel's memory).

    Returns
    -------
    int
        -1, or the row of the first cable whose geometry is undefined.
    """
    m = cp.shape[0]
    xs = x[0:13].tolist()
    spl = sp.tolist()  # Python floats: the scalar part runs on them
    R = _quat_matrix(xs[3:7])
    bad, l, u, rb = pulley_geometry(xs[0:3], R, cp[:, 0:3], cp[:, 3:6], RA, cp[:, 6])
    vx, vy, vz, wx, wy, wz = xs[7:13]
    cx, cy, cz = _cross(wx, wy, wz, rb[0], rb[1], rb[2])
    ld = -(u[0] * (vx + cx) + u[1] * (vy + cy) + u[2] * (vz + cz))
    ldot[:] = ld
    RD, iG = cp[:, 7], cp[:, 8]
    phi, om = x[13 : 13 + m], x[13 + m : 13 + 2 * m]
    lu = cp[:, 9] + RD * phi / iG
    lud = RD * om / iG
    e = l - lu
    f = cp[:, 10] / lu * e + cp[:, 11] * (ld - lud)
    f = np.where(e > 0.0, np.where(f < 0.0, 0.0, f), 0.0)  # slack (e <= 0): no force, whatever the rate
    f_plat[:] = f
    mu = spl[28]
    fw = f * (1.0 - mu * np.tanh(lud / spl[29])) if mu > 0.0 else f
    f_winch[:] = fw
    fu = f * u
    mx, my, mz = _cross(rb[0], rb[1], rb[2], fu[0], fu[1], fu[2])
    F0, F1, F2, M0, M1, M2 = _seqsum(np.stack([fu[0], fu[1], fu[2], mx, my, mz])).tolist()
    n0 = 13 + m
    if spl[27] > 0.5:  # locked drives
        dx[13 : 13 + 3 * m] = 0.0
        tau[:] = 0.0
    else:
        err = omc - om
        t_raw = spl[25] * err + x[13 + 2 * m : 13 + 3 * m]
        tmax = cp[:, 13]
        t = np.minimum(tmax, np.maximum(-tmax, t_raw))
        tau[:] = t
        windup = ((t_raw > tmax) & (err > 0.0)) | ((t_raw < -tmax) & (err < 0.0))
        dx[13:n0] = om
        dx[n0 : n0 + m] = (t + fw * RD / iG) / cp[:, 12]
        dx[n0 + m : n0 + 2 * m] = np.where(windup, 0.0, spl[26] * err)  # conditional integration
    g0, g1, g2 = spl[13:16]
    # gravity of the platform
    mp = spl[34]
    pcx, pcy, pcz = _rot(R, spl[35:38])
    F0 += mp * g0
    F1 += mp * g1
    F2 += mp * g2
    mx, my, mz = _cross(pcx, pcy, pcz, mp * g0, mp * g1, mp * g2)
    M0 += mx
    M1 += my
    M2 += mz
    mode = int(spl[24] + 0.5)
    mo = spl[16]
    hx, hy, hz = _rot(R, spl[21:24])
    k0 = 13 + 3 * m
    jx, jy, jz = (float(v) for v in jam)
    if mode == 1:
        ocx, ocy, ocz = _rot(R, spl[30:33])
        wg0, wg1, wg2 = s_load * mo * g0, s_load * mo * g1, s_load * mo * g2
        F0 += wg0
        F1 += wg1
        F2 += wg2
        mx, my, mz = _cross(ocx, ocy, ocz, wg0, wg1, wg2)
        M0 += mx
        M1 += my
        M2 += mz
        F0 += jx
        F1 += jy
        F2 += jz
        mx, my, mz = _cross(hx, hy, hz, jx, jy, jz)
        M0 += mx
        M1 += my
        M2 += mz
        dx[k0 : k0 + 6] = 0.0
    elif mode == 2:
        ox, oy, oz, ovx, ovy, ovz = x[k0 : k0 + 6].tolist()
        cx, cy, cz = _cross(wx, wy, wz, hx, hy, hz)
        hvx, hvy, hvz = vx + cx, vy + cy, vz + cz
        dxo = ox - (xs[0] + hx)
        dyo = oy - (xs[1] + hy)
        dzo = oz - (xs[2] + hz)
        dist = math.sqrt(dxo * dxo + dyo * dyo + dzo * dzo)
        rvx, rvy, rvz = ovx - hvx, ovy - hvy, ovz - hvz
        Fo0 = s_load * mo * g0 + jx
        Fo1 = s_load * mo * g1 + jy
        Fo2 = s_load * mo * g2 + jz
        if dist > 1e-9:
            n_0, n_1, n_2 = dxo / dist, dyo / dist, dzo / dist
            ext = dist - spl[17]
            rdot = n_0 * rvx + n_1 * rvy + n_2 * rvz
            T = 0.0
            if ext > 0.0:
                T = spl[18] * ext + spl[19] * rdot
                if T < 0.0:
                    T = 0.0
            ds = spl[20]
            p0 = T * n_0 + ds * (rvx - rdot * n_0)  # force of the rope on the platform (at the hook)
            p1 = T * n_1 + ds * (rvy - rdot * n_1)
            p2 = T * n_2 + ds * (rvz - rdot * n_2)
            Fo0 -= p0
            Fo1 -= p1
            Fo2 -= p2
            F0 += p0
            F1 += p1
            F2 += p2
            mx, my, mz = _cross(hx, hy, hz, p0, p1, p2)
            M0 += mx
            M1 += my
            M2 += mz
        td = (1.0 - s_load) * spl[33]
        Fo0 -= td * ovx
        Fo1 -= td * ovy
        Fo2 -= td * ovz
        dx[k0 : k0 + 6] = (ovx, ovy, ovz, Fo0 / mo, Fo1 / mo, Fo2 / mo)
    else:
        dx[k0 : k0 + 6] = 0.0
    # Newton-Euler about the platform origin with the cog at rho = R c:
    #   [m I, -m [rho]x; m [rho]x, I_o] [a; alpha] = rhs,  I_o = I_c + m (|rho|^2 I - rho rho^T),
    # solved through its Schur complement I_o + m [rho]x^2 = I_c (inertia about the cog, world):
    #   alpha = I_c^-1 (rhs_ang - rho x rhs_lin),  a = rhs_lin / m + rho x alpha.
    mb = spl[0]
    rx, ry, rz = _rot(R, spl[1:4])
    Ib = (spl[4:7], spl[7:10], spl[10:13])
    Ic = _rrt(R, Ib)  # R I_b R^T
    rr = rx * rx + ry * ry + rz * rz
    rho = (rx, ry, rz)
    Io = [[Ic[i][j] + mb * ((rr if i == j else 0.0) - rho[i] * rho[j]) for j in range(3)] for i in range(3)]
    Iinv = _rrt(R, _inv3(spl[4:13]))  # I_c^-1 = R I_b^-1 R^T
    c0, c1, c2 = _cross(wx, wy, wz, rx, ry, rz)
    cc0, cc1, cc2 = _cross(wx, wy, wz, c0, c1, c2)
    Iw0, Iw1, Iw2 = _rot(Io, (wx, wy, wz))
    gy0, gy1, gy2 = _cross(wx, wy, wz, Iw0, Iw1, Iw2)
    r0, r1, r2 = F0 - mb * cc0, F1 - mb * cc1, F2 - mb * cc2
    r3, r4, r5 = M0 - gy0, M1 - gy1, M2 - gy2
    t0, t1, t2 = _cross(rx, ry, rz, r0, r1, r2)
    a0, a1, a2 = _rot(Iinv, (r3 - t0, r4 - t1, r5 - t2))
    t0, t1, t2 = _cross(rx, ry, rz, a0, a1, a2)
    qw, qx, qy, qz = xs[3:7]
    ax, ay, az = _cross(wx, wy, wz, qx, qy, qz)
    dx[0:13] = (
        vx, vy, vz,
        -0.5 * (wx * qx + wy * qy + wz * qz),
        0.5 * (qw * wx + ax), 0.5 * (qw * wy + ay), 0.5 * (qw * wz + az),
        r0 / mb + t0, r1 / mb + t1, r2 / mb + t2, a0, a1, a2,
    )  # fmt: skip
    return bad


def rk4_advance(x, omc, s0, s1, jam0, jam1, cp, RA, sp, dt, n_sub, f_plat, f_winch, tau, ldot, ws=None,
                rk=None) -> int:  # fmt: skip
    """Advance ``x`` in place by ``n_sub`` RK4 steps of ``dt`` seconds.

    The motor commands ``omc`` are held (zero-order hold of the controller); they are clipped in
    place on entry to ``[-omega_max, omega_max]`` (``cp[:, 14]``; a non-finite command counts as
    0); the load share and the jam force are interpolated linearly from ``s0``/``jam0`` at the
    start to ``s1``/``jam1`` at the end; the quaternion is normalised after each step. On return
    ``f_plat``, ``f_winch``, ``tau`` and ``ldot`` hold the values at the final state. ``ws`` and
    ``rk`` (:func:`workspace`) are accepted for the compiled kernel's signature.

    Returns
    -------
    int
        -1, the row of a cable whose geometry became invalid, or ``m`` if the state became
        non-finite.
    """
    wmax = cp[:, 14]
    v = np.where(np.isfinite(omc), omc, 0.0)
    omc[:] = np.minimum(wmax, np.maximum(-wmax, v))
    jam0 = np.asarray(jam0, dtype=float)
    jam1 = np.asarray(jam1, dtype=float)
    djam = jam1 - jam0
    bad = -1
    T = dt * n_sub
    k1, k2, k3, k4 = (np.empty_like(x) for _ in range(4))
    for k in range(n_sub):
        for stage, (frac, base, h, out) in enumerate(
            (
                (k * dt / T, None, 0.0, k1),
                ((k + 0.5) * dt / T, k1, 0.5 * dt, k2),
                ((k + 0.5) * dt / T, k2, 0.5 * dt, k3),
                ((k + 1.0) * dt / T, k3, dt, k4),
            )
        ):
            src = x if stage == 0 else x + h * base
            s = s0 + (s1 - s0) * frac
            b = evaluate(src, omc, s, jam0 + djam * frac, cp, RA, sp, out, f_plat, f_winch, tau, ldot)
            if b >= 0 and bad < 0:
                bad = b
        x += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        q = x[3:7]
        qn = math.sqrt(float(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]))
        x[3:7] = q / qn
    b = evaluate(x, omc, s1, jam1, cp, RA, sp, k1, f_plat, f_winch, tau, ldot)
    if b >= 0 and bad < 0:
        bad = b
    if bad < 0 and not np.all(np.isfinite(x)):
        return cp.shape[0]  # diverged
    return bad


def workspace(cp: np.ndarray, nx: int) -> tuple[np.ndarray, np.ndarray]:
    """Work arrays ``(ws, rk)`` of :func:`evaluate` / :func:`rk4_advance` and their compiled twins.

    ``ws`` (``work_doubles(m)``,) is the compiled kernels' work memory; ``rk`` (6, nx) is kept for
    the signature of :func:`rk4_advance`.
    """
    return np.zeros(work_doubles(cp.shape[0])), np.zeros((6, nx))


def kernels() -> dict[str, Callable[..., Any]]:
    """The reference kernels ``{"evaluate", "rk4_advance"}`` (plain numpy, no compilation)."""
    return {"evaluate": evaluate, "rk4_advance": rk4_advance}
