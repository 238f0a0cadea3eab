"""Single-pose pulley kinematics kernels for the 1 kHz loop (numba if available).

These work on plain arrays of one robot (``a`` frame anchors ``(m, 3)``, ``b``
platform anchors ``(m, 3)``, ``RA`` pulley frames ``(m, 3, 3)``, ``rp`` pulley
radii ``(m,)``) and write into caller-owned buffers, so a control step does not
allocate. They follow DESIGN.md section 3.1 exactly (same formulas as
:func:`cablerobot.kinematics.cable_geometry`, which the tests compare against).
"""

from __future__ import annotations

import math

import numpy as np

from cablerobot.control._jit import compiled

__all__ = [
    "check_encoders",
    "check_forces",
    "drive_check",
    "euler_matrix",
    "fk_gauss_newton",
    "guard_command",
    "ik_structure",
    "kernels",
    "loss_check",
    "matrix_euler",
    "pid_update",
    "position_step",
    "project_nullspace",
    "pulley_geometry",
    "wrench_check",
]


def euler_matrix(al: float, be: float, ga: float, R: np.ndarray) -> None:
    """Write ``Rz(ga) Ry(be) Rx(al)`` into ``R`` (3, 3)."""
    ca, cb, cc = math.cos(al), math.cos(be), math.cos(ga)
    sa, sb, sc = math.sin(al), math.sin(be), math.sin(ga)
    R[0, 0] = cc * cb
    R[0, 1] = cc * sb * sa - sc * ca
    R[0, 2] = cc * sb * ca + sc * sa
    R[1, 0] = sc * cb
    R[1, 1] = sc * sb * sa + cc * ca
    R[1, 2] = sc * sb * ca - cc * sa
    R[2, 0] = -sb
    R[2, 1] = cb * sa
    R[2, 2] = cb * ca


def matrix_euler(R: np.ndarray, out: np.ndarray) -> None:
    """Write the angles ``[alpha, beta, gamma]`` of ``R = Rz Ry Rx`` into ``out`` (3,)."""
    out[1] = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    out[0] = math.atan2(R[2, 1], R[2, 2])
    out[2] = math.atan2(R[1, 0], R[0, 0])


def pulley_geometry(r, R, a, b, RA, rp, l, u, rb) -> int:
    """Cable lengths, unit vectors and rotated platform anchors at one pose.

    Parameters
    ----------
    r : (3,) position, R : (3, 3) orientation of the platform.
    a, b, RA, rp : robot arrays (see module docstring).
    l : (m,) out, cable lengths (m); u : (m, 3) out, unit vectors platform ->
    frame (leaving point); rb : (m, 3) out, ``R b_i``.

    Returns
    -------
    int
        -1 if every cable is valid, else the index of the first cable whose
        geometry is undefined (platform point inside a pulley or on its axis).
    """
    m = a.shape[0]
    bad = -1
    for i in range(m):
        px = r[0]
        py = r[1]
        pz = r[2]
        for j in range(3):
            s = R[j, 0] * b[i, 0] + R[j, 1] * b[i, 1] + R[j, 2] * b[i, 2]
            rb[i, j] = s
        px += rb[i, 0]
        py += rb[i, 1]
        pz += rb[i, 2]
        dx = px - a[i, 0]
        dy = py - a[i, 1]
        dz = pz - a[i, 2]
        rpi = rp[i]
        if rpi <= 0.0:
            ln = math.sqrt(dx * dx + dy * dy + dz * dz)
            if ln <= 0.0:
                if bad < 0:
                    bad = i
                ln = 1.0
            l[i] = ln
            u[i, 0] = -dx / ln
            u[i, 1] = -dy / ln
            u[i, 2] = -dz / ln
            continue
        vx = RA[i, 0, 0] * dx + RA[i, 1, 0] * dy + RA[i, 2, 0] * dz
        vy = RA[i, 0, 1] * dx + RA[i, 1, 1] * dy + RA[i, 2, 1] * dz
        vz = RA[i, 0, 2] * dx + RA[i, 1, 2] * dy + RA[i, 2, 2] * dz
        rho = math.sqrt(vx * vx + vy * vy)
        BM = math.sqrt((rho - rpi) ** 2 + vz * vz)
        if rho < 1e-12 or BM <= rpi:
            if bad < 0:
                bad = i
            l[i] = 1.0
            u[i, 0] = 0.0
            u[i, 1] = 0.0
            u[i, 2] = 1.0
            continue
        cg = vx / rho
        sg = vy / rho
        lf = math.sqrt(BM * BM - rpi * rpi)
        # beta = acos(lf / BM) + acos(vz / BM), by the angle sum (one atan2
        # instead of two acos, a cos and a sin): sin of the first angle is
        # rp / BM, of the second (rho - rp) / BM (signed, as in kinematics.inverse: the
        # tangent point also for rho < rp).
        c1 = lf / BM
        s1 = rpi / BM
        c2 = vz / BM
        s2 = (rho - rpi) / BM
        cb = c1 * c2 - s1 * s2
        sb = s1 * c2 + c1 * s2
        beta = math.atan2(sb, cb)
        if beta < 0.0:
            beta += 2.0 * math.pi
        l[i] = lf + rpi * beta
        loc_r = rpi * (1.0 - cb)
        lx = cg * loc_r
        ly = sg * loc_r
        lz = rpi * sb
        for j in range(3):
            Cj = a[i, j] + RA[i, j, 0] * lx + RA[i, j, 1] * ly + RA[i, j, 2] * lz
            pj = px if j == 0 else (py if j == 1 else pz)
            u[i, j] = (Cj - pj) / lf
    return bad


def ik_structure(pose, a, b, RA, rp, R, l, u, rb, AT) -> int:
    """Pulley IK and structure matrix ``A^T`` (6, m) at one spatial pose (6,).

    Writes ``R`` (3, 3), ``l`` (m,), ``u``/``rb`` (m, 3) and ``AT`` (6, m);
    returns the status of :func:`pulley_geometry`.
    """
    euler_matrix(pose[3], pose[4], pose[5], R)
    bad = pulley_geometry(pose[:3], R, a, b, RA, rp, l, u, rb)
    m = a.shape[0]
    for i in range(m):
        AT[0, i] = u[i, 0]
        AT[1, i] = u[i, 1]
        AT[2, i] = u[i, 2]
        AT[3, i] = rb[i, 1] * u[i, 2] - rb[i, 2] * u[i, 1]
        AT[4, i] = rb[i, 2] * u[i, 0] - rb[i, 0] * u[i, 2]
        AT[5, i] = rb[i, 0] * u[i, 1] - rb[i, 1] * u[i, 0]
    return bad


def fk_gauss_newton(lengths, guess, a, b, RA, rp, iterations, tol, out) -> float:
    """Forward kinematics by Gauss-Newton from a warm start (spatial robots).

    Solves ``min |l(y) - lengths|`` with the analytic Jacobian ``-A E`` (``E``
    the Euler-rate matrix) for at most ``iterations`` steps or until the step is
    below ``tol`` (m/rad). Writes the pose into ``out`` (6,) and returns the
    largest length residual (m); returns ``inf`` if the geometry became invalid.
    """
    m = a.shape[0]
    R = np.empty((3, 3))
    l = np.empty(m)
    u = np.empty((m, 3))
    rb = np.empty((m, 3))
    AT = np.empty((6, m))
    J = np.empty((m, 6))
    y = guess.copy()
    resid = np.empty(m)
    for _it in range(iterations):
        if ik_structure(y, a, b, RA, rp, R, l, u, rb, AT) >= 0:
            out[:] = y
            return np.inf
        be = y[4]
        ga = y[5]
        # E columns: Rz Ry e_x, Rz e_y, e_z
        e00 = math.cos(ga) * math.cos(be)
        e10 = math.sin(ga) * math.cos(be)
        e20 = -math.sin(be)
        e01 = -math.sin(ga)
        e11 = math.cos(ga)
        for i in range(m):
            resid[i] = l[i] - lengths[i]
            J[i, 0] = -AT[0, i]
            J[i, 1] = -AT[1, i]
            J[i, 2] = -AT[2, i]
            J[i, 3] = -(AT[3, i] * e00 + AT[4, i] * e10 + AT[5, i] * e20)
            J[i, 4] = -(AT[3, i] * e01 + AT[4, i] * e11)
            J[i, 5] = -AT[5, i]
        JTJ = J.T @ J
        g = J.T @ resid
        step = np.linalg.solve(JTJ, g)
        y -= step
        if np.max(np.abs(step)) < tol:
            break
    ik_structure(y, a, b, RA, rp, R, l, u, rb, AT)
    out[:] = y
    return np.max(np.abs(l - lengths))




def position_step(pose, a, b, RA, rp, l0, scale, kv, phi, R, l, u, rb, AT, phi_d, omega) -> int:
    """IK, ``A^T`` and the position law ``omega = Kv (phi_d - phi)`` at one spatial pose.

    ``phi_d = (l - l_0) scale`` with ``scale = i_G / R_D``. Writes ``R``, ``l``,
    ``u``, ``rb``, ``AT``, ``phi_d`` and ``omega``; returns the status of
    :func:`pulley_geometry`.
    """
    bad = ik_structure(pose, a, b, RA, rp, R, l, u, rb, AT)
    for i in range(a.shape[0]):
        phi_d[i] = (l[i] - l0[i]) * scale[i]
        omega[i] = kv * (phi_d[i] - phi[i])
    return bad


def pid_update(error, kp, ki, kd, dt, alpha, lim, integral, ef, started, active, u) -> None:
    """One step of the per-cable force PID (see :class:`cablerobot.control.ForcePID`).

    Cables with ``active[i] == 0`` get ``u[i] = 0`` and keep their states.
    """
    for i in range(error.shape[0]):
        if active[i] == 0:
            u[i] = 0.0
            continue
        e = error[i]
        ui = kp * e
        if kd > 0.0:
            if not started:
                ef[i] = e
            d = (e - ef[i]) * alpha
            ui += d * (kd / dt)
            ef[i] += d
        tmp = integral[i] + ki * dt * e
        u_try = ui + tmp
        if not ((u_try > lim and e > 0.0) or (u_try < -lim and e < 0.0)):
            integral[i] = tmp
        ui += integral[i]
        u[i] = min(lim, max(-lim, ui))


def project_nullspace(N, idx, full, loop, v, tmp, keep) -> None:
    """Decay the part of ``v`` (m,) outside ``span(N)``: ``v_a <- N N^T v_a + keep (I - N N^T) v_a``.

    ``N`` (k, rho) is an orthonormal basis of ``ker A^T`` of the ``k`` planned
    cables ``idx`` (all ``m`` in order when ``full``); ``tmp`` (rho,) is scratch;
    ``keep`` in ``[0, 1]`` is the share of the outside part kept this cycle
    (``exp(-dt / tau)``; 0 projects fully). Entries of cables with
    ``loop[i] == 0`` (not in the force loop) are set to 0 first; entries of
    unplanned cables are left alone. This keeps the force PID's integral in the
    nullspace at rest: a component outside it (accumulated while infeasible
    targets were clamped, or left from the nullspace of an earlier pose) would
    pull the platform off its pose, and the error of a feasible cycle (which
    lies in the nullspace) could never unwind it. While the platform moves that
    component stands in for the velocity feed-forward, so it decays with a time
    constant instead of being cut every cycle.
    """
    k = N.shape[0]
    rho = N.shape[1]
    for i in range(k):
        j = i if full else idx[i]
        if loop[j] == 0:
            v[j] = 0.0
    for c in range(rho):
        s = 0.0
        for i in range(k):
            j = i if full else idx[i]
            s += N[i, c] * v[j]
        tmp[c] = s
    for i in range(k):
        j = i if full else idx[i]
        s = 0.0
        for c in range(rho):
            s += N[i, c] * tmp[c]
        v[j] = s + keep * (v[j] - s)


def check_forces(f, f_prev, same, lo, hi, max_jump, freeze_n, flags) -> int:
    """Plausibility of the force readings ``f`` (m,) against range, rate and freezing.

    ``flags[i]`` gets a bit mask: 1 non-finite, 2 outside ``[lo, hi]``, 4 a jump
    larger than ``max_jump`` since the previous finite reading ``f_prev``, 8 the
    same value for ``freeze_n`` readings in a row (``same`` counts them).
    Updates ``f_prev`` and ``same``; returns the number of flagged cables.
    """
    count = 0
    for i in range(f.shape[0]):
        fl = 0
        v = f[i]
        if not math.isfinite(v):
            fl = 1
        else:
            if v < lo or v > hi:
                fl |= 2
            p = f_prev[i]
            if math.isfinite(p):
                if abs(v - p) > max_jump:
                    fl |= 4
                if v == p:
                    same[i] += 1
                    if same[i] >= freeze_n:
                        fl |= 8
                else:
                    same[i] = 0
            f_prev[i] = v
        flags[i] = fl
        if fl != 0:
            count += 1
    return count


def check_encoders(phi, phi_prev, max_step, flags) -> int:
    """Encoder readings ``phi`` (m,) that moved more than ``max_step`` (rad) in one cycle or are non-finite.

    Sets ``flags[i]`` to 1 for those (else 0), copies ``phi`` into ``phi_prev``
    and returns the count.
    """
    count = 0
    for i in range(phi.shape[0]):
        v = phi[i]
        if not math.isfinite(v) or abs(v - phi_prev[i]) > max_step:
            flags[i] = 1
            count += 1
        else:
            flags[i] = 0
        phi_prev[i] = v
    return count


def drive_check(phi, phi_prev, omega_prev, dt, a, thr, err, sat, cable_ok, enc_ok) -> int:
    """Low-pass ``err`` of (command - encoder speed); count of drives newly beyond ``thr`` (rad/s)."""
    count = 0
    for i in range(phi.shape[0]):
        e = (1.0 - a) * err[i] + a * (omega_prev[i] - (phi[i] - phi_prev[i]) / dt)
        err[i] = e
        if abs(e) > thr and not sat[i] and cable_ok[i] == 1 and enc_ok[i]:
            count += 1
    return count


def loss_check(f, loss_force, cable_ok, low, need) -> int:
    """Count cycles of finite readings below ``loss_force``; number of cables that reached ``need``."""
    count = 0
    for i in range(f.shape[0]):
        v = f[i]
        if cable_ok[i] == 1 and math.isfinite(v) and v < loss_force:
            low[i] += 1
            if low[i] >= need:
                count += 1
        else:
            low[i] = 0
    return count


def wrench_check(w, w_ref, a) -> float:
    """Distance of the force part of ``w`` from ``w_ref`` (3,), then low-pass ``w_ref`` by ``a``."""
    d = 0.0
    for j in range(3):
        d += (w[j] - w_ref[j]) ** 2
        w_ref[j] += a * (w[j] - w_ref[j])
    return math.sqrt(d)


def guard_command(om, speed_max, out_prev) -> int:
    """Replace non-finite commands by 0, clip to ``speed_max``, copy to ``out_prev``; count of non-finite."""
    bad = 0
    for i in range(om.shape[0]):
        v = om[i]
        if not math.isfinite(v):
            v = 0.0
            bad += 1
        v = min(speed_max[i], max(-speed_max[i], v))
        om[i] = v
        out_prev[i] = v
    return bad


_NAMES = (
    "euler_matrix",
    "matrix_euler",
    "pulley_geometry",
    "ik_structure",
    "fk_gauss_newton",
    "position_step",
    "pid_update",
    "project_nullspace",
    "check_forces",
    "check_encoders",
    "drive_check",
    "loss_check",
    "wrench_check",
    "guard_command",
)


def kernels() -> dict:
    """The kernels of this module, compiled with numba when available (see :mod:`._jit`)."""
    return compiled(globals(), _NAMES)
