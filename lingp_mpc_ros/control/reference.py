"""Turn position/velocity(/acceleration) references into full state and input references."""

from __future__ import annotations

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.model.dynamics import NU, NX


def reference_states(reference: np.ndarray, horizon: int, gravity_mps2: float) -> tuple[np.ndarray, np.ndarray]:
    """State references r_0..r_N and normalized input references s_0..s_{N-1}.

    Parameters
    ----------
    reference
        (N+1, 12) full states; or (N+1, 6) positions (m) and velocities (m/s), world frame;
        or (N+1, 9) positions, velocities and accelerations (m/s^2), world frame. With
        accelerations, the hover-linearized flat outputs give the tilt (pitch = a_x / g,
        roll = -a_y / g at yaw 0) and the collective input (u / u_hover - 1 = a_z / g).
    horizon
        N.
    gravity_mps2
        g (m/s^2).

    Returns
    -------
    (x_ref (N+1, 12), u_ref (N, 4))
    """
    ref = np.asarray(reference, dtype=float)
    if ref.ndim != 2 or ref.shape[0] != horizon + 1 or ref.shape[1] not in (6, 9, 12):
        raise DataError(f"reference: expected shape ({horizon + 1}, 6 | 9 | 12), got {ref.shape}")
    if not np.isfinite(ref).all():
        raise DataError("reference: contains non-finite values")
    u_ref = np.zeros((horizon, NU))
    if ref.shape[1] == NX:
        return ref.copy(), u_ref
    x_ref = np.zeros((horizon + 1, NX))
    x_ref[:, 0:3] = ref[:, 0:3]
    x_ref[:, 6:9] = ref[:, 3:6]
    if ref.shape[1] == 9:
        # (roll, pitch) = (a_y / -g, a_x / g) = (-a_y / g, a_x / g) exactly; two numpy calls, as
        # this runs every control step.
        x_ref[:, 3:5] = ref[:, 7:5:-1] / np.array([-gravity_mps2, gravity_mps2])
        u_ref[:] = ref[:horizon, 8:9] / gravity_mps2
    return x_ref, u_ref
