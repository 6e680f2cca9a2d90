"""The impedance law's arithmetic as one compiled kernel (numba), for the 1 kHz loop.

:class:`peg_search.impedance.ImpedanceController` documents the law; this is its arithmetic after
Pinocchio has computed {P}'s pose, Jacobian and C dq + g. Per-command values are packed once per
50 Hz command into ``params`` (layout below). ``tests/test_impedance.py`` holds the kernel equal to
the equation written with plain linear algebra.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["N_PARAMS", "law_kernel", "pack_params"]

# Layout of ``params``.
P_D, TWIST_D, K_T, D_T, K_R, D_R, RPY_D, MAX_ERR, F_FF, M_FF, POINT, Q_NULL, K_NULL, D_NULL = (
    0, 3, 9, 12, 15, 18, 21, 24, 25, 28, 31, 34, 41, 42,
)  # fmt: skip
N_PARAMS = 43


def pack_params(
    position_d: np.ndarray, twist_d: np.ndarray, k_t: object, d_t: object, k_r: object, d_r: object,
    rpy_d: np.ndarray, max_error: float, wrench_ff: np.ndarray, point_ff: np.ndarray, q_null: np.ndarray,
    k_null: float, d_null: float,
) -> np.ndarray:  # fmt: skip
    """Pack one command's values into the kernel's parameter vector."""
    return np.concatenate(
        [
            position_d,
            twist_d,
            k_t,
            d_t,
            k_r,
            d_r,
            rpy_d,
            [max_error],
            wrench_ff,
            point_ff,
            q_null,
            [k_null, d_null],
        ]
    ).astype(np.float64)


@numba.njit(cache=True, fastmath=False)
def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@numba.njit(cache=True, fastmath=False)
def law_kernel(
    q: np.ndarray,
    dq: np.ndarray,
    position: np.ndarray,
    rotation: np.ndarray,
    jacobian: np.ndarray,
    nonlinear: np.ndarray,
    params: np.ndarray,
    torque_limit: np.ndarray,
    out: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """Write tau into ``out`` (see ImpedanceController for the law)."""
    nv = q.shape[0]
    twist = np.zeros(6)
    for i in range(6):
        s = 0.0
        for j in range(nv):
            s += jacobian[i, j] * dq[j]
        twist[i] = s
    wrench = np.zeros(6)
    # translation: saturated spring and damper, in {W}
    e = np.empty(3)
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
    local = np.zeros(3)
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
    r = np.zeros(3)
    for i in range(3):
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
    posture = np.empty(nv)
    for j in range(nv):
        posture[j] = params[K_NULL] * (params[Q_NULL + j] - q[j]) - params[D_NULL] * dq[j]
    a = np.zeros((6, 6))
    b = np.zeros(6)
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
        s = nonlinear[j] + posture[j]
        for i in range(6):
            s += jacobian[i, j] * (wrench[i] - b[i])
        limit = torque_limit[j]
        out[j] = min(max(s, -limit), limit)
