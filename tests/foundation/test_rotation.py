"""lingp_mpc_ros.rotation against scipy.spatial.transform.Rotation, finite differences and round trips.

Conventions (docs/CONVENTIONS.md): quaternions (x, y, z, w) as scipy's ``as_quat``; rpy with
R = Rz(yaw) Ry(pitch) Rx(roll), which is scipy's intrinsic "ZYX" with angles (yaw, pitch, roll).
Tolerance 1e-12 where both sides are closed forms in float64 (a few dozen roundings of O(1)
numbers), unless a test says otherwise.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.rotation import (
    euler_rate_matrix, quaternion_multiply, quaternion_to_matrix, quaternion_to_rpy, rotate_by_quaternion,
    rpy_to_matrix, rpy_to_quaternion, small_rotvec_to_quaternion,
)

TOL = 1e-12


def random_rpy(n: int, seed: int, max_pitch_rad: float = 1.5) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(-max_pitch_rad, max_pitch_rad, n),
                     rng.uniform(-np.pi, np.pi, n)], axis=-1)


def random_quaternions(n: int, seed: int) -> np.ndarray:
    """Quaternions of random length in [0.1, 10] (the functions normalise)."""
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True) * rng.uniform(0.1, 10.0, (n, 1))


def scipy_rpy(rpy: np.ndarray) -> Rotation:
    return Rotation.from_euler("ZYX", np.asarray(rpy)[..., ::-1])


def same_rotation(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """q_b with the sign of q_a (q and -q are the same rotation)."""
    return q_b * np.sign(np.sum(q_a * q_b, axis=-1, keepdims=True))


def test_quaternion_to_matrix_matches_scipy():
    q = random_quaternions(200, seed=1)
    np.testing.assert_allclose(quaternion_to_matrix(q), Rotation.from_quat(q).as_matrix(), rtol=0, atol=TOL)


def test_rpy_to_matrix_matches_scipy():
    rpy = random_rpy(200, seed=2)
    np.testing.assert_allclose(rpy_to_matrix(rpy), scipy_rpy(rpy).as_matrix(), rtol=0, atol=TOL)


def test_rpy_to_quaternion_matches_scipy():
    rpy = random_rpy(200, seed=3)
    q = rpy_to_quaternion(rpy)
    expected = scipy_rpy(rpy).as_quat()
    np.testing.assert_allclose(q, same_rotation(q, expected), rtol=0, atol=TOL)


def test_quaternion_to_rpy_matches_scipy():
    q = random_quaternions(200, seed=4)
    expected = Rotation.from_quat(q).as_euler("ZYX")[:, ::-1]
    keep = np.abs(expected[:, 1]) < 1.5  # away from gimbal lock, where scipy picks roll = 0
    # Pitch comes out of arcsin, whose slope 1/cos(pitch) < 15 here amplifies rounding.
    np.testing.assert_allclose(quaternion_to_rpy(q)[keep], expected[keep], rtol=0, atol=1e-11)


def test_round_trips():
    rpy = random_rpy(500, seed=5)
    np.testing.assert_allclose(quaternion_to_rpy(rpy_to_quaternion(rpy)), rpy, rtol=0, atol=1e-11)
    q = random_quaternions(500, seed=6)
    unit = q / np.linalg.norm(q, axis=1, keepdims=True)
    back = rpy_to_quaternion(quaternion_to_rpy(q))
    np.testing.assert_allclose(same_rotation(unit, back), unit, rtol=0, atol=1e-10)
    np.testing.assert_allclose(rpy_to_matrix(quaternion_to_rpy(q)), quaternion_to_matrix(q), rtol=0, atol=1e-10)


def test_leading_axes_broadcast_and_single_values():
    rpy = random_rpy(12, seed=7).reshape(3, 4, 3)
    q = rpy_to_quaternion(rpy)
    assert q.shape == (3, 4, 4)
    for fn, arg, tail in ((rpy_to_matrix, rpy, (3, 3)), (euler_rate_matrix, rpy, (3, 3)),
                          (rpy_to_quaternion, rpy, (4,)), (quaternion_to_rpy, q, (3,)),
                          (quaternion_to_matrix, q, (3, 3))):
        batched = fn(arg)
        assert batched.shape == arg.shape[:-1] + tail, fn.__name__
        singles = np.array([fn(row) for row in arg.reshape(-1, arg.shape[-1])])
        np.testing.assert_array_equal(batched.reshape(singles.shape), singles, err_msg=fn.__name__)
    dq = small_rotvec_to_quaternion(0.01 * rpy)
    np.testing.assert_allclose(quaternion_multiply(dq, q)[1, 2], quaternion_multiply(dq[1, 2], q[1, 2]), atol=TOL)


def test_quaternion_multiply_is_scipy_composition():
    a, b = random_quaternions(100, seed=8), random_quaternions(100, seed=9)
    ab = quaternion_multiply(a, b)
    expected = (Rotation.from_quat(a) * Rotation.from_quat(b)).as_matrix()
    np.testing.assert_allclose(Rotation.from_quat(ab).as_matrix(), expected, rtol=0, atol=TOL)
    # The Hamilton product of the raw quaternions multiplies their lengths.
    np.testing.assert_allclose(np.linalg.norm(ab, axis=1), np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1),
                               rtol=1e-12)


def test_euler_rate_matrix_by_finite_differences():
    """R^T dR/dt = [omega]x when d(rpy)/dt = W omega; dR/dt by central differences on scipy's R."""
    rng = np.random.default_rng(10)
    h = 1e-5
    for rpy in random_rpy(50, seed=11, max_pitch_rad=1.3):
        omega = rng.normal(size=3)
        rate = euler_rate_matrix(rpy) @ omega
        r_dot = (scipy_rpy(rpy + h * rate).as_matrix() - scipy_rpy(rpy - h * rate).as_matrix()) / (2 * h)
        skew = scipy_rpy(rpy).as_matrix().T @ r_dot
        expected = np.array([[0, -omega[2], omega[1]], [omega[2], 0, -omega[0]], [-omega[1], omega[0], 0]])
        # Truncation h^2 |rate|^3 (|rate| < 30 at pitch 1.3) plus rounding eps / h: below 1e-6.
        np.testing.assert_allclose(skew, expected, rtol=0, atol=1e-6)


def test_small_rotvec_to_quaternion_axis_exact_angle_atan():
    rng = np.random.default_rng(12)
    v = rng.normal(size=(100, 3)) * rng.uniform(1e-4, 0.05, (100, 1))
    angle = np.linalg.norm(v, axis=1, keepdims=True)
    expected = Rotation.from_rotvec(v / angle * 2 * np.arctan(angle / 2)).as_quat()
    q = small_rotvec_to_quaternion(v)
    np.testing.assert_allclose(q, same_rotation(q, expected), rtol=0, atol=TOL)


def test_rotate_by_quaternion_matches_scipy():
    rng = np.random.default_rng(13)
    for q, v in zip(random_quaternions(50, seed=14), rng.normal(size=(50, 3))):
        rot = Rotation.from_quat(q)
        np.testing.assert_allclose(rotate_by_quaternion(q, v), rot.apply(v), rtol=0, atol=TOL)
        np.testing.assert_allclose(rotate_by_quaternion(q, v, inverse=True), rot.inv().apply(v), rtol=0, atol=TOL)


@pytest.mark.parametrize("bad", [[0.0, 0.0, 0.0, 0.0], [np.nan, 0.0, 0.0, 1.0], [np.inf, 0.0, 0.0, 1.0]])
@pytest.mark.parametrize("fn", [quaternion_to_rpy, quaternion_to_matrix])
def test_unusable_quaternion_is_named(fn, bad):
    batch = np.array([[0.0, 0.0, 0.0, 1.0], bad])
    with pytest.raises(DataError, match=r"quaternion \[.*\]: expected a finite non-zero quaternion"):
        fn(batch)
    with pytest.raises(DataError, match=r"quaternion \[.*\]: expected a finite non-zero quaternion"):
        fn(np.array(bad))


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_gimbal_lock(sign):
    # At pitch = +-90 deg exactly only roll -+ yaw is defined; the clip keeps pitch finite.
    q = rpy_to_quaternion(np.array([0.3, sign * np.pi / 2, -0.2]))
    rpy = quaternion_to_rpy(q)
    assert np.all(np.isfinite(rpy))
    assert abs(rpy[1] - sign * np.pi / 2) < 2e-8  # arcsin(1 - eps) = pi/2 - sqrt(2 eps)
    # A micro-radian away the angles are determined again and reproduce the rotation.
    near = np.array([0.3, sign * (np.pi / 2 - 1e-6), -0.2])
    np.testing.assert_allclose(rpy_to_matrix(quaternion_to_rpy(rpy_to_quaternion(near))), rpy_to_matrix(near),
                               rtol=0, atol=1e-8)
