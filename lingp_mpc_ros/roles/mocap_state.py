"""A drone's 12-state from motion-capture poses alone: an alpha-beta filter for velocity and body rates.

Motion capture (``/poses``, ``/<cf>/pose``) measures position and attitude only; the MPC's state
x = [p, rpy, v, omega] also needs the world velocity and the body rates. Per pose sample at time
t_k (s), with dt = t_k - t_{k-1}:

- position: predict p^- = p + v dt, residual r = z - p^-, then p = p^- + alpha r and
  v = v + (beta / dt) r (the alpha-beta filter: a steady-state Kalman filter of a
  constant-velocity model; alpha, beta in (0, 1] and (0, 2) trade noise against lag);
- attitude: the measured quaternion is kept (mocap's attitude noise is small), and the body
  rates are the finite difference omega = rotvec(q_{k-1}^-1 q_k) / dt, low-passed with the
  same beta as a gain (omega += beta (omega_meas - omega)).

The first sample gives v = omega = 0. A sample with a non-increasing stamp is ignored (mocap
re-sends, out of order); a gap longer than ``max_gap_s`` restarts the filter at the sample, since
its velocity would be stale. :meth:`MocapStateFilter.state` returns the state at the last
sample's time; it does not predict to "now" (the consumer knows its latency).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.rotation import quaternion_multiply, quaternion_to_rpy


@dataclasses.dataclass(frozen=True)
class MocapFilterParams:
    """Gains of :class:`MocapStateFilter` (params/nodes.yaml ``/mpc_controller`` ``mocap_*``).

    Attributes
    ----------
    alpha
        Position gain, in (0, 1].
    beta
        Velocity (and body-rate) gain, in (0, 2).
    max_gap_s
        A longer gap between samples (s) restarts the filter.
    """

    alpha: float = 0.6
    beta: float = 0.25
    max_gap_s: float = 0.1

    def __post_init__(self) -> None:
        if not 0.0 < self.alpha <= 1.0:
            raise ParameterError(f"mocap filter: alpha={self.alpha!r}: expected 0 < alpha <= 1")
        if not 0.0 < self.beta < 2.0:
            raise ParameterError(f"mocap filter: beta={self.beta!r}: expected 0 < beta < 2")
        if not self.max_gap_s > 0.0:
            raise ParameterError(f"mocap filter: max_gap_s={self.max_gap_s!r}: expected a positive number of seconds")


def _rotvec_of(q_xyzw: np.ndarray) -> np.ndarray:
    """Rotation vector (rad) of a unit quaternion (x, y, z, w), the short way round."""
    q = q_xyzw if q_xyzw[3] >= 0.0 else -q_xyzw
    s = math.sqrt(float(q[0] ** 2 + q[1] ** 2 + q[2] ** 2))
    if s < 1e-12:
        return 2.0 * q[0:3]
    return (2.0 * math.atan2(s, float(q[3])) / s) * q[0:3]


class MocapStateFilter:
    """The 12-state of one drone from its stream of mocap poses (see the module docstring)."""

    def __init__(self, params: MocapFilterParams | None = None) -> None:
        self.params = params or MocapFilterParams()
        self.t_s: float | None = None
        self._p = np.zeros(3)
        self._v = np.zeros(3)
        self._q = np.array([0.0, 0.0, 0.0, 1.0])
        self._w = np.zeros(3)

    def update(self, t_s: float, position_m: np.ndarray, quaternion_xyzw: np.ndarray) -> bool:
        """Take the pose measured at ``t_s`` (s): position (3,) (m, world), attitude (x, y, z, w).

        Returns False (and changes nothing) for a non-finite or non-increasing sample.
        """
        z = np.asarray(position_m, dtype=float).reshape(3)
        q = np.asarray(quaternion_xyzw, dtype=float).reshape(4)
        norm = float(np.linalg.norm(q))
        if not (math.isfinite(t_s) and np.all(np.isfinite(z)) and math.isfinite(norm) and norm > 1e-9):
            return False
        q = q / norm
        if self.t_s is not None and t_s <= self.t_s:
            return False
        if self.t_s is None or t_s - self.t_s > self.params.max_gap_s:
            self.t_s, self._p, self._v, self._q, self._w = t_s, z, np.zeros(3), q, np.zeros(3)
            return True
        dt = t_s - self.t_s
        a, b = self.params.alpha, self.params.beta
        p_pred = self._p + self._v * dt
        r = z - p_pred
        self._p = p_pred + a * r
        self._v = self._v + (b / dt) * r
        q_prev_inv = np.array([-self._q[0], -self._q[1], -self._q[2], self._q[3]])
        w_meas = _rotvec_of(quaternion_multiply(q_prev_inv, q)) / dt  # body frame: q_prev^-1 q
        self._w = self._w + b * (w_meas - self._w)
        self._q = q
        self.t_s = t_s
        return True

    def state(self) -> np.ndarray:
        """(12,) [p (m, world), rpy (rad), v (m/s, world), omega (rad/s, body)] at :attr:`t_s`; NaN before a sample."""
        if self.t_s is None:
            return np.full(12, np.nan)
        return np.concatenate([self._p, quaternion_to_rpy(self._q), self._v, self._w])

    @property
    def quaternion_xyzw(self) -> np.ndarray:
        """The last measured attitude (x, y, z, w)."""
        return self._q.copy()
