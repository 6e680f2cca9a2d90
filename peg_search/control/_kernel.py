"""The impedance law's arithmetic as one compiled kernel (numba), for the 1 kHz loop.

:class:`peg_search.control.impedance.ImpedanceController` documents the law; this is its arithmetic after
Pinocchio has computed the joint Jacobians, the pose of the peg's joint and C dq + g. Per-command
values are packed once per 50 Hz command into ``params`` (layout below). ``tests/test_impedance.py`` holds the kernel equal to
the equation written with plain linear algebra.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["N_PARAMS", "N_WORK", "law_kernel", "pack_gains", "pack_params"]

# Layout of ``params``: first what each command sets (the joint feed-forward last), then the
# constant block, which many commands share (packed once per gain set, :func:`pack_gains`): gains,
# torque limits, and the placement of {P} on the peg's joint (rotation row by row, then translation).
P_D, TWIST_D, RPY_D, F_FF, M_FF, POINT, Q_NULL, TAU_FF = 0, 3, 9, 12, 15, 18, 21, 28
K_T, D_T, K_R, D_R, MAX_ERR, K_NULL, D_NULL, LIMIT, FRAME_R, FRAME_P = (
    35, 38, 41, 44, 47, 48, 49, 50, 57, 66,
)  # fmt: skip
N_PARAMS = 69
#: Scratch entries :func:`law_kernel` needs for a 7-joint arm.
N_WORK = 124


def pack_gains(
    k_t: object, d_t: object, k_r: object, d_r: object, max_error: float, k_null: float, d_null: float,
    torque_limit: np.ndarray, frame_rotation: np.ndarray, frame_translation: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """Pack a gain set, the torque limits and {P}'s placement on its joint into the constant block."""
    return np.concatenate(
        [
            k_t,
            d_t,
            k_r,
            d_r,
            [max_error, k_null, d_null],
            torque_limit,
            np.ravel(frame_rotation),
            frame_translation,
        ]
    ).astype(np.float64)


def pack_params(
    position_d: np.ndarray, twist_d: np.ndarray, rpy_d: np.ndarray, wrench_ff: np.ndarray,
    point_ff: np.ndarray, q_null: np.ndarray, torque_ff: np.ndarray, gains_block: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """Pack one command's values and its gains block into the kernel's parameter vector."""
    return np.concatenate([position_d, twist_d, rpy_d, wrench_ff, point_ff, q_null, torque_ff, gains_block])


@numba.njit(cache=True, fastmath=False)
def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@numba.njit(cache=True, fastmath=False)
def law_kernel(
    q: np.ndarray,
    dq: np.ndarray,
    rotation_joint: np.ndarray,
    position_joint: np.ndarray,
    jacobian_world: np.ndarray,
    nonlinear: np.ndarray,
    params: np.ndarray,
    work: np.ndarray,
    out: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """Write tau into ``out`` (see ImpedanceController for the law).

    ``rotation_joint`` and ``position_joint`` are the pose of the peg's joint in {W};
    ``jacobian_world`` the joints' Jacobian in Pinocchio's WORLD convention (the twist at {W}'s
    origin, shape (6, nv)); ``work`` scratch space of at least :data:`N_WORK` entries, so that the
    kernel allocates nothing. {P}'s pose and its Jacobian at {P}'s origin (LOCAL_WORLD_ALIGNED)
    follow from these:

    .. math::

        R = R_j R_f, \\quad p = R_j p_f + p_j, \\quad
        J_P = \\begin{bmatrix} J_v - [p]_\\times J_\\omega \\\\ J_\\omega \\end{bmatrix}
    """
    nv = q.shape[0]
    jacobian = work[70 : 70 + 6 * nv].reshape((6, nv))
    rotation = work[112:121].reshape((3, 3))
    position = work[121:124]
    for i in range(3):
        s = 0.0
        for k in range(3):
            s += rotation_joint[i, k] * params[FRAME_P + k]
        position[i] = s + position_joint[i]
        for j in range(3):
            s = 0.0
            for k in range(3):
                s += rotation_joint[i, k] * params[FRAME_R + 3 * k + j]
            rotation[i, j] = s
    p0, p1, p2 = position[0], position[1], position[2]
    for c in range(nv):
        w0, w1, w2 = jacobian_world[3, c], jacobian_world[4, c], jacobian_world[5, c]
        jacobian[0, c] = jacobian_world[0, c] - (p1 * w2 - p2 * w1)
        jacobian[1, c] = jacobian_world[1, c] - (p2 * w0 - p0 * w2)
        jacobian[2, c] = jacobian_world[2, c] - (p0 * w1 - p1 * w0)
        jacobian[3, c] = w0
        jacobian[4, c] = w1
        jacobian[5, c] = w2
    twist = work[0:6]
    wrench = work[6:12]
    e = work[12:15]
    local = work[15:18]
    r = work[18:21]
    b = work[21:27]
    a = work[27:63].reshape((6, 6))
    posture = work[63 : 63 + nv]
    for i in range(6):
        s = 0.0
        for j in range(nv):
            s += jacobian[i, j] * dq[j]
        twist[i] = s
    # translation: saturated spring and damper, in {W}
    norm2 = 0.0
    for i in range(3):
        e[i] = params[P_D + i] - position[i]
        norm2 += e[i] * e[i]
    max_err = params[MAX_ERR]
    scale = max_err / math.sqrt(norm2) if norm2 > max_err * max_err else 1.0
    for i in range(3):
        wrench[i] = params[K_T + i] * e[i] * scale + params[D_T + i] * (params[TWIST_D + i] - twist[i])
    # rotation: roll-pitch-yaw of R = Rz Ry Rx; T^T m = K_r (phi_d - phi) in closed form
    roll = math.atan2(rotation[2, 1], rotation[2, 2])
    pitch = math.atan2(-rotation[2, 0], math.sqrt(rotation[2, 1] ** 2 + rotation[2, 2] ** 2))
    yaw = math.atan2(rotation[1, 0], rotation[0, 0])
    k_x = params[K_R] * _wrap(params[RPY_D] - roll)
    k_y = params[K_R + 1] * _wrap(params[RPY_D + 1] - pitch)
    k_z = params[K_R + 2] * _wrap(params[RPY_D + 2] - yaw)
    cy, sy = math.cos(yaw), math.sin(yaw)
    u = (k_x + math.sin(pitch) * k_z) / math.cos(pitch)
    wrench[3] = cy * u - sy * k_y
    wrench[4] = sy * u + cy * k_y
    wrench[5] = k_z
    # rotational damping, diagonal in the tool frame: R D R^T (omega_d - omega)
    for i in range(3):
        s = 0.0
        for j in range(3):
            s += rotation[j, i] * (params[TWIST_D + 3 + j] - twist[3 + j])
        local[i] = params[D_R + i] * s
    for i in range(3):
        s = 0.0
        for j in range(3):
            s += rotation[i, j] * local[j]
        wrench[3 + i] += s
    # feed-forward wrench F at {a}: [f; m + r x f], r = R a
    for i in range(3):
        r[i] = 0.0
        for j in range(3):
            r[i] += rotation[i, j] * params[POINT + j]
    f0, f1, f2 = params[F_FF], params[F_FF + 1], params[F_FF + 2]
    wrench[0] += f0
    wrench[1] += f1
    wrench[2] += f2
    wrench[3] += params[M_FF] + r[1] * f2 - r[2] * f1
    wrench[4] += params[M_FF + 1] + r[2] * f0 - r[0] * f2
    wrench[5] += params[M_FF + 2] + r[0] * f1 - r[1] * f0
    # null space: posture - J^T (J J^T)^-1 J posture, by Cholesky of J J^T
    for j in range(nv):
        posture[j] = params[K_NULL] * (params[Q_NULL + j] - q[j]) - params[D_NULL] * dq[j]
    for i in range(6):
        for k in range(i + 1):
            s = 0.0
            for j in range(nv):
                s += jacobian[i, j] * jacobian[k, j]
            a[i, k] = s
        s = 0.0
        for j in range(nv):
            s += jacobian[i, j] * posture[j]
        b[i] = s
    for i in range(6):  # in-place Cholesky, lower triangle
        for k in range(i):
            a[i, i] -= a[i, k] * a[i, k]
        a[i, i] = math.sqrt(a[i, i])
        for m in range(i + 1, 6):
            for k in range(i):
                a[m, i] -= a[m, k] * a[i, k]
            a[m, i] /= a[i, i]
    for i in range(6):  # forward substitution
        for k in range(i):
            b[i] -= a[i, k] * b[k]
        b[i] /= a[i, i]
    for i in range(5, -1, -1):  # back substitution
        for k in range(i + 1, 6):
            b[i] -= a[k, i] * b[k]
        b[i] /= a[i, i]
    for j in range(nv):
        s = nonlinear[j] + posture[j] + params[TAU_FF + j]
        for i in range(6):
            s += jacobian[i, j] * (wrench[i] - b[i])
        limit = params[LIMIT + j]
        out[j] = min(max(s, -limit), limit)
