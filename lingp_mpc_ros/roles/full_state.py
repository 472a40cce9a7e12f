"""The full-state setpoint (Crazyswarm2's ``cmd_full_state``) an MPC plan stands for.

A Crazyflie under Crazyswarm2 cannot take rotor commands at the control rate; it takes a full
state (pose, twist, acceleration) and tracks it with its onboard controller (Mellinger or
Brescianini). From the MPC's plan — predicted states x_0..x_N and inputs u_0..u_{N-1} — the
setpoint ``lead`` steps ahead is

- pose and twist: x_lead (position, attitude, world velocity, body rates);
- acceleration: what the planned input u_lead produces beyond gravity,
  a = (kf sum_i u_lead,i / m) R(rpy_lead) e_z - g e_z, the thrust the onboard controller then adds
  as feed-forward. The planned input includes the MPC's compensation of the predicted
  disturbance (the LinGP term), which a plain finite difference of the predicted velocities would
  cancel against the disturbance itself.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lingp_mpc_ros.model.quad_params import QuadrotorParams
from lingp_mpc_ros.rotation import rpy_to_matrix


@dataclasses.dataclass(frozen=True)
class FullStateSetpoint:
    """A full-state setpoint, world frame; ``acceleration_mps2`` excludes gravity (0 at hover)."""

    position_m: np.ndarray
    rpy_rad: np.ndarray
    velocity_mps: np.ndarray
    angular_velocity_body_radps: np.ndarray
    acceleration_mps2: np.ndarray


def full_state_from_plan(predicted_states: np.ndarray, predicted_inputs_sq: np.ndarray, lead: int,
                         model: QuadrotorParams) -> FullStateSetpoint | None:
    """The setpoint ``lead`` steps into the plan (see the module docstring); None if that step is not finite.

    Parameters
    ----------
    predicted_states
        (N+1, 12) [p (m), rpy (rad), v (m/s, world), omega (rad/s, body)].
    predicted_inputs_sq
        (N, 4) squared rotor speeds ((rad/s)^2).
    lead
        Steps ahead, 0 <= lead < N.
    model
        The MPC's vehicle model (mass, kf, gravity).
    """
    x = np.asarray(predicted_states, dtype=float)[lead]
    u = np.asarray(predicted_inputs_sq, dtype=float)[lead]
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u))):
        return None
    thrust_mps2 = model.kf_n_per_radps2 * float(np.sum(u)) / model.mass_kg
    acc = thrust_mps2 * rpy_to_matrix(x[3:6])[:, 2] - np.array([0.0, 0.0, model.gravity_mps2])
    return FullStateSetpoint(x[0:3], x[3:6], x[6:9], x[9:12], acc)
