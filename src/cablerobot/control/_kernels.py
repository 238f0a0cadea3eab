"""Reference kernels of the control loop in plain Python / numpy (no numba).

The compiled C core (``core_c/``) runs the controllers; these are the readable reference and the
fallback without a compiler. They work on plain arrays of one robot (``a`` frame anchors
``(m, 3)``, ``b`` platform anchors ``(m, 3)``, ``RA`` pulley frames ``(m, 3, 3)``, ``rp`` pulley
radii ``(m,)``) and write into caller-owned buffers. The per-cable checks and the PID are
vectorised over the cables (numpy); the single-pose geometry (:func:`pulley_geometry`,
:func:`euler_matrix`, :func:`matrix_euler`, :func:`ik_structure`) stays as scalar loops that the
plant's kernel compiles (``simulation/_plant_kernel.py``). They follow DESIGN.md section 3.1
exactly (same formulas as :func:`cablerobot.kinematics.cable_geometry`, which the tests compare
against).
"""

from __future__ import annotations

import math

import numpy as np

from cablerobot.kinematics.fast import _ik_numpy

__all__ = [
    "check_encoders",
    "check_forces",
    "drive_check",
    "euler_matrix",
    "fk_gauss_newton",
    "guard_command",
    "ik_structure",
    "ik_structure_np",
    "kernels",
    "loss_check",
    "matrix_euler",
    "pid_update",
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


def ik_structure_np(y, a, b, RA, rp, l, AT) -> int:
    """Vectorised :func:`ik_structure` at one spatial pose ``y`` (6,): the numpy pulley IK of
    :mod:`cablerobot.kinematics.fast` (same formulas and checks, swivel tolerance 1e-12).

    Writes ``l`` (m,) and ``AT`` (6, m); returns -1, or a cable whose geometry is
    undefined (then ``l``, ``AT`` are not written).
    """
    code = _ik_numpy(y, a, b, rp, RA, 0, 1e-12, l, AT)
    return -1 if code == 0 else code % 1000


def fk_gauss_newton(lengths, guess, a, b, RA, rp, iterations, tol, out) -> float:
    """Forward kinematics by Gauss-Newton from a warm start (spatial robots).

    Solves ``min |l(y) - lengths|`` with the analytic Jacobian ``-A E`` (``E``
    the Euler-rate matrix) for at most ``iterations`` steps or until the step is
    below ``tol`` (m/rad). Writes the pose into ``out`` (6,) and returns the
    largest length residual (m); returns ``inf`` if the geometry became invalid.
    """
    m = a.shape[0]
    l = np.empty(m)
    AT = np.empty((6, m))
    y = np.array(guess, dtype=float)
    for _it in range(iterations):
        if ik_structure_np(y, a, b, RA, rp, l, AT) >= 0:
            out[:] = y
            return np.inf
        be, ga = y[4], y[5]
        # E columns: Rz Ry e_x, Rz e_y, e_z
        E = np.array(
            [
                [math.cos(ga) * math.cos(be), -math.sin(ga), 0.0],
                [math.sin(ga) * math.cos(be), math.cos(ga), 0.0],
                [-math.sin(be), 0.0, 1.0],
            ]
        )
        J = np.empty((m, 6))
        J[:, :3] = -AT[:3].T
        J[:, 3:] = -(AT[3:].T @ E)
        resid = l - lengths
        step = np.linalg.solve(J.T @ J, J.T @ resid)
        y -= step
        if np.max(np.abs(step)) < tol:
            break
    if ik_structure_np(y, a, b, RA, rp, l, AT) >= 0:
        out[:] = y
        return np.inf
    out[:] = y
    return float(np.max(np.abs(l - lengths)))


def pid_update(error, kp, ki, kd, dt, alpha, lim, integral, ef, started, active, u) -> None:
    """One step of the per-cable force PID (see :class:`cablerobot.control.ForcePID`).

    Cables with ``active[i] == 0`` get ``u[i] = 0`` and keep their states. The integral
    ``I += Ki dt e`` is taken only where it does not push ``u`` further beyond ``lim`` in the
    direction of ``e`` (anti-windup); the derivative acts on the error low-passed by ``alpha``.
    """
    act = active != 0
    e = error
    ui = kp * e
    if kd > 0.0:
        if not started:
            np.copyto(ef, e, where=act)
        d = (e - ef) * alpha
        ui = ui + d * (kd / dt)
        ef += np.where(act, d, 0.0)
    tmp = integral + ki * dt * e
    u_try = ui + tmp
    block = ((u_try > lim) & (e > 0.0)) | ((u_try < -lim) & (e < 0.0))
    np.copyto(integral, tmp, where=act & ~block)
    ui = ui + integral
    np.minimum(lim, np.maximum(-lim, ui), out=u)
    u[~act] = 0.0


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
    sel = slice(None) if full else idx
    va = np.where(loop[sel] == 0, 0.0, v[sel])
    np.dot(N.T, va, out=tmp)
    s = N @ tmp
    v[sel] = s + keep * (va - s)


def check_forces(f, f_prev, same, lo, hi, max_jump, freeze_n, flags) -> int:
    """Plausibility of the force readings ``f`` (m,) against range, rate and freezing.

    ``flags[i]`` gets a bit mask: 1 non-finite, 2 outside ``[lo, hi]``, 4 a jump
    larger than ``max_jump`` since the previous finite reading ``f_prev``, 8 the
    same value for ``freeze_n`` readings in a row (``same`` counts them).
    Updates ``f_prev`` and ``same``; returns the number of flagged cables.
    """
    fin = np.isfinite(f)
    with np.errstate(invalid="ignore"):
        both = fin & np.isfinite(f_prev)
        rng = fin & ((f < lo) | (f > hi))
        jump = both & (np.abs(f - f_prev) > max_jump)
        eq = both & (f == f_prev)
    same[eq] += 1
    same[both & ~eq] = 0
    frozen = eq & (same >= freeze_n)
    flags[:] = (~fin) * 1 + rng * 2 + jump * 4 + frozen * 8
    np.copyto(f_prev, f, where=fin)
    return int(np.count_nonzero(flags))


def check_encoders(phi, phi_prev, max_step, flags) -> int:
    """Encoder readings ``phi`` (m,) that moved more than ``max_step`` (rad) in one cycle or are non-finite.

    Sets ``flags[i]`` to 1 for those (else 0), copies ``phi`` into ``phi_prev``
    and returns the count.
    """
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(phi) | (np.abs(phi - phi_prev) > max_step)
    flags[:] = bad
    phi_prev[:] = phi
    return int(np.count_nonzero(bad))


def drive_check(phi, phi_prev, omega_prev, dt, a, thr, err, sat, cable_ok, enc_ok) -> int:
    """Low-pass ``err`` of (command - encoder speed); count of drives newly beyond ``thr`` (rad/s)."""
    err[:] = (1.0 - a) * err + a * (omega_prev - (phi - phi_prev) / dt)
    return int(np.count_nonzero((np.abs(err) > thr) & ~sat & (cable_ok == 1) & enc_ok))


def loss_check(f, loss_force, cable_ok, low, need) -> int:
    """Count cycles of finite readings below ``loss_force``; number of cables that reached ``need``."""
    with np.errstate(invalid="ignore"):
        cond = (cable_ok == 1) & np.isfinite(f) & (f < loss_force)
    low[cond] += 1
    low[~cond] = 0
    return int(np.count_nonzero(cond & (low >= need)))


def wrench_check(w, w_ref, a) -> float:
    """Distance of the force part of ``w`` from ``w_ref`` (3,), then low-pass ``w_ref`` by ``a``."""
    d = 0.0
    for j in range(3):
        e = float(w[j]) - float(w_ref[j])
        d += e * e
        w_ref[j] += a * e
    return math.sqrt(d)


def guard_command(om, speed_max, out_prev) -> int:
    """Replace non-finite commands by 0, clip to ``speed_max``, copy to ``out_prev``; count of non-finite."""
    fin = np.isfinite(om)
    bad = int(om.size - np.count_nonzero(fin))
    if bad:
        om[~fin] = 0.0
    np.minimum(speed_max, np.maximum(-speed_max, om), out=om)
    out_prev[:] = om
    return bad


_NAMES = (
    "euler_matrix",
    "matrix_euler",
    "pulley_geometry",
    "ik_structure",
    "ik_structure_np",
    "fk_gauss_newton",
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
    """Name -> function of this module's kernels (plain Python / numpy; no compilation)."""
    return {name: globals()[name] for name in _NAMES}
