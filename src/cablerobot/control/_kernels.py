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
    "euler_matrix",
    "fk_gauss_newton",
    "ik_structure",
    "kernels",
    "matrix_euler",
    "pulley_geometry",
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


_NAMES = ("euler_matrix", "matrix_euler", "pulley_geometry", "ik_structure", "fk_gauss_newton")


def kernels() -> dict:
    """The kernels of this module, compiled with numba when available (see :mod:`._jit`)."""
    return compiled(globals(), _NAMES)
