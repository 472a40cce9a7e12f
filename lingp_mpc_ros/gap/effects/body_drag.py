"""Quadratic body (parasitic) drag: air pushing on the airframe at speed, ``f = -c v |v|`` (N, world).

Distinct from rotor drag, which is linear in the velocity and grows with the rotor speed; this
one is quadratic in the airspeed and independent of the thrust. Separate gains across and along
the vertical (the frame's area differs seen from the side and from above).
"""

from __future__ import annotations

import numpy as np

from lingp_mpc_ros.gap.effects.base import CandidateEffect


class BodyDrag(CandidateEffect):
    name = "body_drag"
    summary = "quadratic body drag: f = -diag(c_xy, c_xy, c_z) v |v| (world frame)"
    gain_names = ("c_xy_n_per_mps2", "c_z_n_per_mps2")
    gain_bounds = ((0.0, np.inf), (0.0, np.inf))  # drag opposes the motion

    def basis(self, data, shape, constants) -> np.ndarray:
        v = data.velocity_mps
        quad = -v * np.linalg.norm(v, axis=1)[:, None]
        out = np.zeros((len(data), 3, 2))
        out[:, :2, 0] = quad[:, :2]
        out[:, 2, 1] = quad[:, 2]
        return out
