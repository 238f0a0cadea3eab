"""Compiled right-hand side and RK4 stepper of the plant (numba if available).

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

import numpy as np

from cablerobot.control._jit import compiled
from cablerobot.control._kernels import pulley_geometry

__all__ = ["N_SP", "SP", "evaluate", "kernels", "rk4_advance", "workspace"]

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


def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


def _quat_matrix(q, R):
    w, x, y, z = q[0], q[1], q[2], q[3]
    R[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[0, 1] = 2.0 * (x * y - w * z)
    R[0, 2] = 2.0 * (x * z + w * y)
    R[1, 0] = 2.0 * (x * y + w * z)
    R[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[1, 2] = 2.0 * (y * z - w * x)
    R[2, 0] = 2.0 * (x * z - w * y)
    R[2, 1] = 2.0 * (y * z + w * x)
    R[2, 2] = 1.0 - 2.0 * (x * x + y * y)


def _solve_spd6(M, rhs, out, L, y):
    """Solve the 6x6 symmetric positive definite system ``M out = rhs`` (Cholesky; ``L``, ``y`` work)."""
    for j in range(6):
        s = M[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, 6):
            s = M[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    for i in range(6):
        s = rhs[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(5, -1, -1):
        s = y[i]
        for k in range(i + 1, 6):
            s -= L[k, i] * out[k]
        out[i] = s / L[i, i]


def evaluate(x, omc, s_load, jam, cp, RA, sp, dx, f_plat, f_winch, tau, ldot, ws):
    """Right-hand side ``dx = f(x)`` and the cable forces at state ``x``.

    Parameters
    ----------
    x : (19 + 3m,) state; omc : (m,) motor speed commands (rad/s, already
    limited); s_load : float in [0, 1], share of the object's weight carried by
    the hook; jam : (3,) extra force on the object / hook (N, world).

    Writes ``dx``, ``f_plat`` (force at the platform, N), ``f_winch`` (force at
    the winch after guidance friction, N), ``tau`` (motor torque, N m) and
    ``ldot`` (geometric length rate, m/s). ``ws`` is the work space of
    :func:`workspace`. Returns the index of an invalid cable or -1.
    """
    m = cp.shape[0]
    R, l, u, rb, M, L, rhs, acc, yv, F, Mo, Io, a, b, rp = ws
    _quat_matrix(x[3:7], R)
    bad = pulley_geometry(x[0:3], R, a, b, RA, rp, l, u, rb)
    vx, vy, vz = x[7], x[8], x[9]
    wx, wy, wz = x[10], x[11], x[12]
    for j in range(3):
        F[j] = 0.0
        Mo[j] = 0.0
    locked = sp[27] > 0.5
    mu = sp[28]
    veps = sp[29]
    kpv = sp[25]
    kiv = sp[26]
    for i in range(m):
        cx, cy, cz = _cross(wx, wy, wz, rb[i, 0], rb[i, 1], rb[i, 2])
        ld = -(u[i, 0] * (vx + cx) + u[i, 1] * (vy + cy) + u[i, 2] * (vz + cz))
        ldot[i] = ld
        RD = cp[i, 7]
        iG = cp[i, 8]
        phi = x[13 + i]
        om = x[13 + m + i]
        lu = cp[i, 9] + RD * phi / iG
        lud = RD * om / iG
        e = l[i] - lu
        f = 0.0
        if e > 0.0:
            f = cp[i, 10] / lu * e + cp[i, 11] * (ld - lud)
            if f < 0.0:
                f = 0.0
        f_plat[i] = f
        fw = f
        if mu > 0.0:
            fw = f * (1.0 - mu * math.tanh(lud / veps))
        f_winch[i] = fw
        F[0] += f * u[i, 0]
        F[1] += f * u[i, 1]
        F[2] += f * u[i, 2]
        mx, my, mz = _cross(rb[i, 0], rb[i, 1], rb[i, 2], f * u[i, 0], f * u[i, 1], f * u[i, 2])
        Mo[0] += mx
        Mo[1] += my
        Mo[2] += mz
        if locked:
            dx[13 + i] = 0.0
            dx[13 + m + i] = 0.0
            dx[13 + 2 * m + i] = 0.0
            tau[i] = 0.0
        else:
            err = omc[i] - om
            t_raw = kpv * err + x[13 + 2 * m + i]
            tmax = cp[i, 13]
            t = min(tmax, max(-tmax, t_raw))
            tau[i] = t
            dz = kiv * err
            if (t_raw > tmax and err > 0.0) or (t_raw < -tmax and err < 0.0):
                dz = 0.0  # conditional integration (anti-windup)
            dx[13 + i] = om
            dx[13 + m + i] = (t + fw * RD / iG) / cp[i, 12]
            dx[13 + 2 * m + i] = dz
    g0, g1, g2 = sp[13], sp[14], sp[15]
    # gravity of the platform
    mp = sp[34]
    pcx = R[0, 0] * sp[35] + R[0, 1] * sp[36] + R[0, 2] * sp[37]
    pcy = R[1, 0] * sp[35] + R[1, 1] * sp[36] + R[1, 2] * sp[37]
    pcz = R[2, 0] * sp[35] + R[2, 1] * sp[36] + R[2, 2] * sp[37]
    F[0] += mp * g0
    F[1] += mp * g1
    F[2] += mp * g2
    mx, my, mz = _cross(pcx, pcy, pcz, mp * g0, mp * g1, mp * g2)
    Mo[0] += mx
    Mo[1] += my
    Mo[2] += mz
    mode = int(sp[24] + 0.5)
    mo = sp[16]
    hx = R[0, 0] * sp[21] + R[0, 1] * sp[22] + R[0, 2] * sp[23]
    hy = R[1, 0] * sp[21] + R[1, 1] * sp[22] + R[1, 2] * sp[23]
    hz = R[2, 0] * sp[21] + R[2, 1] * sp[22] + R[2, 2] * sp[23]
    k0 = 13 + 3 * m
    for j in range(6):
        dx[k0 + j] = 0.0
    if mode == 1:
        ocx = R[0, 0] * sp[30] + R[0, 1] * sp[31] + R[0, 2] * sp[32]
        ocy = R[1, 0] * sp[30] + R[1, 1] * sp[31] + R[1, 2] * sp[32]
        ocz = R[2, 0] * sp[30] + R[2, 1] * sp[31] + R[2, 2] * sp[32]
        wg0, wg1, wg2 = s_load * mo * g0, s_load * mo * g1, s_load * mo * g2
        F[0] += wg0
        F[1] += wg1
        F[2] += wg2
        mx, my, mz = _cross(ocx, ocy, ocz, wg0, wg1, wg2)
        Mo[0] += mx
        Mo[1] += my
        Mo[2] += mz
        F[0] += jam[0]
        F[1] += jam[1]
        F[2] += jam[2]
        mx, my, mz = _cross(hx, hy, hz, jam[0], jam[1], jam[2])
        Mo[0] += mx
        Mo[1] += my
        Mo[2] += mz
    elif mode == 2:
        cx, cy, cz = _cross(wx, wy, wz, hx, hy, hz)
        hvx, hvy, hvz = vx + cx, vy + cy, vz + cz
        dxo = x[k0] - (x[0] + hx)
        dyo = x[k0 + 1] - (x[1] + hy)
        dzo = x[k0 + 2] - (x[2] + hz)
        dist = math.sqrt(dxo * dxo + dyo * dyo + dzo * dzo)
        rvx = x[k0 + 3] - hvx
        rvy = x[k0 + 4] - hvy
        rvz = x[k0 + 5] - hvz
        Fo0 = s_load * mo * g0 + jam[0]
        Fo1 = s_load * mo * g1 + jam[1]
        Fo2 = s_load * mo * g2 + jam[2]
        if dist > 1e-9:
            n0, n1, n2 = dxo / dist, dyo / dist, dzo / dist
            ext = dist - sp[17]
            rdot = n0 * rvx + n1 * rvy + n2 * rvz
            T = 0.0
            if ext > 0.0:
                T = sp[18] * ext + sp[19] * rdot
                if T < 0.0:
                    T = 0.0
            ds = sp[20]
            t0 = ds * (rvx - rdot * n0)
            t1 = ds * (rvy - rdot * n1)
            t2 = ds * (rvz - rdot * n2)
            p0 = T * n0 + t0  # force of the rope on the platform (at the hook)
            p1 = T * n1 + t1
            p2 = T * n2 + t2
            Fo0 -= p0
            Fo1 -= p1
            Fo2 -= p2
            F[0] += p0
            F[1] += p1
            F[2] += p2
            mx, my, mz = _cross(hx, hy, hz, p0, p1, p2)
            Mo[0] += mx
            Mo[1] += my
            Mo[2] += mz
        td = (1.0 - s_load) * sp[33]
        Fo0 -= td * x[k0 + 3]
        Fo1 -= td * x[k0 + 4]
        Fo2 -= td * x[k0 + 5]
        dx[k0 + 0] = x[k0 + 3]
        dx[k0 + 1] = x[k0 + 4]
        dx[k0 + 2] = x[k0 + 5]
        dx[k0 + 3] = Fo0 / mo
        dx[k0 + 4] = Fo1 / mo
        dx[k0 + 5] = Fo2 / mo
    # Newton-Euler about the platform origin with the cog at rho = R c
    mb = sp[0]
    rx = R[0, 0] * sp[1] + R[0, 1] * sp[2] + R[0, 2] * sp[3]
    ry = R[1, 0] * sp[1] + R[1, 1] * sp[2] + R[1, 2] * sp[3]
    rz = R[2, 0] * sp[1] + R[2, 1] * sp[2] + R[2, 2] * sp[3]
    for i in range(3):
        for j in range(3):
            acc_ij = 0.0
            for k in range(3):
                for q in range(3):
                    acc_ij += R[i, k] * sp[4 + 3 * k + q] * R[j, q]
            Io[i, j] = acc_ij
    rr = rx * rx + ry * ry + rz * rz
    rho = (rx, ry, rz)
    for i in range(3):
        for j in range(3):
            Io[i, j] += mb * ((rr if i == j else 0.0) - rho[i] * rho[j])
    for i in range(6):
        for j in range(6):
            M[i, j] = 0.0
    for i in range(3):
        M[i, i] = mb
    # -m [rho]x in the upper right, m [rho]x lower left
    M[0, 4] = -mb * (-rz)
    M[0, 5] = -mb * ry
    M[1, 3] = -mb * rz
    M[1, 5] = -mb * (-rx)
    M[2, 3] = -mb * (-ry)
    M[2, 4] = -mb * rx
    for i in range(3):
        for j in range(3):
            M[3 + i, j] = M[j, 3 + i]
            M[3 + i, 3 + j] = Io[i, j]
    c0, c1, c2 = _cross(wx, wy, wz, rx, ry, rz)
    cc0, cc1, cc2 = _cross(wx, wy, wz, c0, c1, c2)
    Iw0 = Io[0, 0] * wx + Io[0, 1] * wy + Io[0, 2] * wz
    Iw1 = Io[1, 0] * wx + Io[1, 1] * wy + Io[1, 2] * wz
    Iw2 = Io[2, 0] * wx + Io[2, 1] * wy + Io[2, 2] * wz
    g0_, g1_, g2_ = _cross(wx, wy, wz, Iw0, Iw1, Iw2)
    rhs[0] = F[0] - mb * cc0
    rhs[1] = F[1] - mb * cc1
    rhs[2] = F[2] - mb * cc2
    rhs[3] = Mo[0] - g0_
    rhs[4] = Mo[1] - g1_
    rhs[5] = Mo[2] - g2_
    _solve_spd6(M, rhs, acc, L, yv)
    dx[0] = vx
    dx[1] = vy
    dx[2] = vz
    qw, qx, qy, qz = x[3], x[4], x[5], x[6]
    dx[3] = -0.5 * (wx * qx + wy * qy + wz * qz)
    ax, ay, az = _cross(wx, wy, wz, qx, qy, qz)
    dx[4] = 0.5 * (qw * wx + ax)
    dx[5] = 0.5 * (qw * wy + ay)
    dx[6] = 0.5 * (qw * wz + az)
    for j in range(6):
        dx[7 + j] = acc[j]
    return bad


def rk4_advance(x, omc, s0, s1, jam0, jam1, cp, RA, sp, dt, n_sub, f_plat, f_winch, tau, ldot, ws, rk) -> int:
    """Advance ``x`` in place by ``n_sub`` RK4 steps of ``dt`` seconds.

    The motor commands ``omc`` are held (zero-order hold of the controller);
    they are clipped on entry to ``[-omega_max, omega_max]`` (``cp[:, 14]``;
    a non-finite command counts as 0);
    the load share and the jam force are interpolated linearly from ``s0``/
    ``jam0`` at the start to ``s1``/``jam1`` at the end. On return ``f_plat``,
    ``f_winch``, ``tau`` and ``ldot`` hold the values at the final state.
    ``ws`` and ``rk`` are the work spaces of :func:`workspace`.
    Returns -1, the index of a cable whose geometry became invalid, or ``m``
    if the state became non-finite.
    """
    nx = x.shape[0]
    for i in range(omc.shape[0]):
        wmax = cp[i, 14]
        v = omc[i]
        if not math.isfinite(v):
            v = 0.0
        omc[i] = min(wmax, max(-wmax, v))
    k1 = rk[0]
    k2 = rk[1]
    k3 = rk[2]
    k4 = rk[3]
    xt = rk[4]
    jam = rk[5, :3]
    bad = -1
    T = dt * n_sub
    for k in range(n_sub):
        for stage in range(4):
            if stage == 0:
                frac = k * dt / T
                src = x
            elif stage == 1:
                frac = (k + 0.5) * dt / T
                for j in range(nx):
                    xt[j] = x[j] + 0.5 * dt * k1[j]
                src = xt
            elif stage == 2:
                frac = (k + 0.5) * dt / T
                for j in range(nx):
                    xt[j] = x[j] + 0.5 * dt * k2[j]
                src = xt
            else:
                frac = (k + 1.0) * dt / T
                for j in range(nx):
                    xt[j] = x[j] + dt * k3[j]
                src = xt
            s = s0 + (s1 - s0) * frac
            for j in range(3):
                jam[j] = jam0[j] + (jam1[j] - jam0[j]) * frac
            out = k1 if stage == 0 else (k2 if stage == 1 else (k3 if stage == 2 else k4))
            b = evaluate(src, omc, s, jam, cp, RA, sp, out, f_plat, f_winch, tau, ldot, ws)
            if b >= 0 and bad < 0:
                bad = b
        for j in range(nx):
            x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        qn = math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6])
        for j in range(3, 7):
            x[j] /= qn
    for j in range(3):
        jam[j] = jam1[j]
    b = evaluate(x, omc, s1, jam, cp, RA, sp, k1, f_plat, f_winch, tau, ldot, ws)
    if b >= 0 and bad < 0:
        bad = b
    if bad < 0:
        for j in range(nx):
            if not math.isfinite(x[j]):
                return cp.shape[0]  # diverged
    return bad


def workspace(cp: np.ndarray, nx: int) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """Preallocated work arrays for :func:`evaluate` (``ws``) and :func:`rk4_advance` (``rk``)."""
    m = cp.shape[0]
    ws = (
        np.empty((3, 3)),
        np.empty(m),
        np.empty((m, 3)),
        np.empty((m, 3)),
        np.empty((6, 6)),
        np.zeros((6, 6)),
        np.empty(6),
        np.empty(6),
        np.empty(6),
        np.empty(3),
        np.empty(3),
        np.empty((3, 3)),
        np.ascontiguousarray(cp[:, 0:3]),
        np.ascontiguousarray(cp[:, 3:6]),
        np.ascontiguousarray(cp[:, 6]),
    )
    return ws, np.zeros((6, nx))


_NAMES = ("pulley_geometry", "_cross", "_quat_matrix", "_solve_spd6", "evaluate", "rk4_advance")


def kernels() -> dict:
    """The plant kernels, compiled with numba when available."""
    return compiled(globals(), _NAMES)
