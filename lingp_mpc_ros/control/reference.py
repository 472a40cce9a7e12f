"""Turn position/velocity(/acceleration) references into full state and input references."""

from __future__ import annotations

import functools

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
    full = ref.dot(reference_matrix(ref.shape[1], gravity_mps2))
    return full[:, :NX], full[:horizon, NX:]


@functools.lru_cache(maxsize=None)
def reference_matrix(width: int, gravity_mps2: float) -> np.ndarray:
    """The linear map of :func:`reference_states` for one reference row, read-only (width, 12 + 4).

    A reference row (6 | 9 | 12,) times it gives [state reference (12,), input reference (4,)]:
    one product per step instead of a copy per block. Its entries are 0, 1 and +-1/g: the
    copied blocks come out exactly, the tilt and the input as a (+-1/g), within a rounding of
    a / (+-g).
    """
    m = np.zeros((width, NX + NU))
    if width == NX:
        m[:, :NX] = np.eye(NX)
    else:
        m[0:3, 0:3] = m[3:6, 6:9] = np.eye(3)
        if width == 9:
            # (roll, pitch) = (-a_y / g, a_x / g) and u / u_hover - 1 = a_z / g on every rotor.
            m[7, 3], m[6, 4] = -1.0 / gravity_mps2, 1.0 / gravity_mps2
            m[8, NX:] = 1.0 / gravity_mps2
    m.setflags(write=False)
    return m
