"""Attitude conversions: quaternions, ZYX Euler angles, rotation matrices (docs/CONVENTIONS.md).

Quaternions are (x, y, z, w), scalar last as in ROS messages. Euler angles are roll, pitch,
yaw (rad) with R = Rz(yaw) Ry(pitch) Rx(roll). Every rotation maps body -> world.

The array functions take the quantity on the last axis (matrices on the last two) and
broadcast over any leading axes, so one call serves one drone, a swarm or a whole flight
log. They are written for small inputs too (the simulator and the controllers call them
every step): few numpy calls, no per-element Python. :func:`rotate_by_quaternion` is the
exception, plain floats for one vector per message.

Pure numpy: the simulator imports this module (tests/sim_bridge/test_dependencies.py).
"""

from __future__ import annotations

import math

import numpy as np

from lingp_mpc_ros.errors import DataError

_MIN_NORM = 1e-9
"""Quaternions shorter than this carry no attitude (rounding of a zero message)."""

# Implementation note: the functions below index transposes, ``a.T[i]``, which is the i-th
# component for any number of leading axes. For one quaternion or one rpy triple that is a
# numpy scalar, whose arithmetic costs a tenth of that of the 0-d array ``a[..., i]`` would
# give (and unpacking ``x, y, z, w = a.T`` iterates, which costs more than four indexings);
# that matters at one call per drone per control period.


def _squared_norm(q: np.ndarray) -> np.ndarray:
    """|q|^2 along the last axis; :class:`DataError` if any quaternion is zero or not finite."""
    n2 = np.add.reduce(q * q, axis=-1)
    # Two reductions and scalar comparisons are cheaper than a mask; NaN fails the first.
    if n2.size and not (n2.min() > _MIN_NORM**2 and n2.max() < np.inf):
        ok = (n2 > _MIN_NORM**2) & (n2 < np.inf)
        raise DataError(f"quaternion {q[~ok][0].tolist()}: expected a finite non-zero quaternion (x, y, z, w)")
    return n2


def _matrices(r: np.ndarray) -> np.ndarray:
    """Matrices built as ``r[i, j]`` of shape (3, 3, reversed leading axes), as (..., 3, 3)."""
    return r.transpose(tuple(range(r.ndim - 1, 1, -1)) + (0, 1))


def quaternion_to_matrix(q_xyzw: np.ndarray) -> np.ndarray:
    """Rotation matrices body -> world of quaternions.

    Parameters
    ----------
    q_xyzw
        (..., 4) quaternions (x, y, z, w), normalised here.

    Returns
    -------
    numpy.ndarray
        (..., 3, 3); column 2 is the body z axis in the world frame.

    Raises
    ------
    DataError
        If a quaternion is zero or not finite.
    """
    q = np.asarray(q_xyzw, dtype=float)
    t = (q / np.sqrt(_squared_norm(q))[..., None]).T
    x, y, z, w = t[0], t[1], t[2], t[3]
    r = np.empty((3, 3) + np.shape(x))
    r[0, 0] = 1 - 2 * (y * y + z * z)
    r[0, 1] = 2 * (x * y - z * w)
    r[0, 2] = 2 * (x * z + y * w)
    r[1, 0] = 2 * (x * y + z * w)
    r[1, 1] = 1 - 2 * (x * x + z * z)
    r[1, 2] = 2 * (y * z - x * w)
    r[2, 0] = 2 * (x * z - y * w)
    r[2, 1] = 2 * (y * z + x * w)
    r[2, 2] = 1 - 2 * (x * x + y * y)
    return _matrices(r)


def quaternion_to_rpy(q_xyzw: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (rad, ZYX) of quaternions.

    Parameters
    ----------
    q_xyzw
        (..., 4) quaternions (x, y, z, w), of any non-zero length.

    Returns
    -------
    numpy.ndarray
        (..., 3); roll and yaw in [-pi, pi], pitch in [-pi/2, pi/2]. At pitch = +-pi/2
        (gimbal lock) roll and yaw are not determined separately and come out of rounding.

    Raises
    ------
    DataError
        If a quaternion is zero or not finite.
    """
    q = np.asarray(q_xyzw, dtype=float)
    n2 = _squared_norm(q)
    t = q.T
    x, y, z, w = t[0], t[1], t[2], t[3]
    xx, yy, zz, ww = x * x, y * y, z * z, w * w
    out = np.empty(q.shape[:-1] + (3,))
    o = out.T
    # The usual unit-quaternion forms with 1 = |q|^2 written out: arctan2 does not care about
    # the length, so only pitch needs it and no normalised copy of q is made.
    o[0] = np.arctan2(2 * (w * x + y * z), ww - xx - yy + zz)
    # Clipping keeps arcsin defined when rounding lands just outside [-1, 1] at pitch = +-90 deg.
    o[1] = np.arcsin(np.minimum(np.maximum(2 * (w * y - z * x) / n2.T, -1.0), 1.0))
    o[2] = np.arctan2(2 * (w * z + x * y), ww + xx - yy - zz)
    return out


def rpy_to_quaternion(rpy_rad: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) (x, y, z, w) of R = Rz(yaw) Ry(pitch) Rx(roll), ``rpy_rad`` (..., 3) in rad."""
    half = np.asarray(rpy_rad, dtype=float) * 0.5
    c, s = np.cos(half).T, np.sin(half).T
    cr, cp, cy, sr, sp, sy = c[0], c[1], c[2], s[0], s[1], s[2]
    out = np.empty(half.shape[:-1] + (4,))
    o = out.T
    o[0] = sr * cp * cy - cr * sp * sy
    o[1] = cr * sp * cy + sr * cp * sy
    o[2] = cr * cp * sy - sr * sp * cy
    o[3] = cr * cp * cy + sr * sp * sy
    return out


def rpy_to_matrix(rpy_rad: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) R = Rz(yaw) Ry(pitch) Rx(roll), body -> world, of ``rpy_rad`` (..., 3)."""
    rpy = np.asarray(rpy_rad, dtype=float)
    c, s = np.cos(rpy).T, np.sin(rpy).T
    cr, cp, cy, sr, sp, sy = c[0], c[1], c[2], s[0], s[1], s[2]
    r = np.empty((3, 3) + np.shape(cr))
    r[0, 0] = cy * cp
    r[0, 1] = cy * sp * sr - sy * cr
    r[0, 2] = cy * sp * cr + sy * sr
    r[1, 0] = sy * cp
    r[1, 1] = sy * sp * sr + cy * cr
    r[1, 2] = sy * sp * cr - cy * sr
    r[2, 0] = -sp
    r[2, 1] = cp * sr
    r[2, 2] = cp * cr
    return _matrices(r)


def euler_rate_matrix(rpy_rad: np.ndarray) -> np.ndarray:
    """W (..., 3, 3) with d(rpy)/dt = W omega_body for ZYX angles ``rpy_rad`` (..., 3).

    Singular at pitch = +-pi/2 (gimbal lock): the entries grow like 1 / cos(pitch).
    """
    t = np.asarray(rpy_rad, dtype=float).T
    roll, pitch = t[0], t[1]
    cr, sr = np.cos(roll), np.sin(roll)
    cp, tp = np.cos(pitch), np.tan(pitch)
    w = np.zeros((3, 3) + np.shape(roll))
    w[0, 0] = 1.0
    w[0, 1] = sr * tp
    w[0, 2] = cr * tp
    w[1, 1] = cr
    w[1, 2] = -sr
    w[2, 1] = sr / cp
    w[2, 2] = cr / cp
    return _matrices(w)


def _hamilton_tensor() -> np.ndarray:
    """Constant C with (a * b)_i = sum_jk C[i, j, k] a_j b_k for quaternions (x, y, z, w)."""
    c = np.zeros((4, 4, 4))
    x, y, z, w = range(4)
    terms = {
        x: [(w, x, 1), (x, w, 1), (y, z, 1), (z, y, -1)],
        y: [(w, y, 1), (x, z, -1), (y, w, 1), (z, x, 1)],
        z: [(w, z, 1), (x, y, 1), (y, x, -1), (z, w, 1)],
        w: [(w, w, 1), (x, x, -1), (y, y, -1), (z, z, -1)],
    }
    for i, entries in terms.items():
        for j, k, sign in entries:
            c[i, j, k] = sign
    return c


_HAMILTON = _hamilton_tensor()


def quaternion_multiply(a_xyzw: np.ndarray, b_xyzw: np.ndarray) -> np.ndarray:
    """Hamilton products a * b (..., 4) of quaternions (x, y, z, w); R(a * b) = R(a) R(b)."""
    # One contraction with a constant tensor: few numpy calls, it runs per mocap sample.
    return np.einsum("ijk,...j,...k->...i", _HAMILTON, a_xyzw, b_xyzw)


def small_rotvec_to_quaternion(rotvec_rad: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) of small rotation vectors (..., 3) (axis * angle, rad): normalised (v/2, 1).

    The axis is exact; the angle is 2 atan(|v|/2) = |v| - |v|^3/12 + ..., a relative error
    below 1e-4 for |v| < 0.03 rad. Used for measurement noise, where that is immaterial and
    speed matters (no trigonometric functions).
    """
    v = np.asarray(rotvec_rad, dtype=float)
    q = np.concatenate([0.5 * v, np.ones(v.shape[:-1] + (1,))], axis=-1)
    return q / np.sqrt((q * q).sum(axis=-1, keepdims=True))


def rotate_by_quaternion(q_xyzw, v, inverse: bool = False) -> tuple[float, float, float]:
    """R(q) v (or R(q)^T v with ``inverse``) for one quaternion (x, y, z, w), normalised here.

    Odometry is converted every control period in every node; numpy's per-call overhead on
    3-vectors would cost more than the arithmetic, hence plain floats and
    v' = v + 2 w (u x v) + 2 u x (u x v) with u = (x, y, z).
    """
    x, y, z, w = (float(c) for c in q_xyzw)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    if inverse:
        x, y, z = -x, -y, -z
    vx, vy, vz = (float(c) for c in v)
    tx, ty, tz = 2 * (y * vz - z * vy), 2 * (z * vx - x * vz), 2 * (x * vy - y * vx)
    return (vx + w * tx + y * tz - z * ty, vy + w * ty + z * tx - x * tz, vz + w * tz + x * ty - y * tx)
