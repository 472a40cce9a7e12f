"""The one flight-data structure every importer produces (one drone, one flight)."""

from __future__ import annotations

import dataclasses
from typing import Optional

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.rotation import quaternion_to_matrix


def _as_array(name: str, value, shape_tail: tuple[int, ...], n: Optional[int]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        raise DataError(f"FlightData.{name}: expected shape (N, {', '.join(map(str, shape_tail))})"
                        f"{'' if shape_tail else ' i.e. (N,)'}, got {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise DataError(f"FlightData.{name}: expected {n} rows (len(t_s)), got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(arr.reshape(arr.shape[0], -1)), axis=1))[0])
        raise DataError(f"FlightData.{name}: non-finite value in row {bad}: {arr[bad]}")
    arr.setflags(write=False)
    return arr


@dataclasses.dataclass(frozen=True)
class FlightData:
    """Time series of one drone in one flight, in SI units and the world frame (z up).

    Required fields are what every source offers; optional ones are ``None`` when the
    source does not log them.

    Attributes
    ----------
    name
        Drone/log identifier (e.g. ``"cf50"``).
    t_s
        (N,) strictly increasing time in s (any origin; drones of one flight share it).
    position_m
        (N, 3) position in m, world frame.
    quaternion_xyzw
        (N, 4) attitude body -> world, scalar last.
    velocity_mps
        (N, 3) velocity in m/s, world frame.
    mass_kg
        Take-off mass in kg (from params: it is not in the logs).
    thrust_n
        (N,) total thrust along body +z in N from the dataset's thrust model, or ``None``.
    acceleration_mps2
        (N, 3) world-frame acceleration INCLUDING the gravity reaction (dv/dt - g, about
        (0, 0, +9.81) at hover), only where the source logs one we trust; else ``None``.
    rotor_thrust_n
        (N, 4) per-rotor thrust in N (rotor order M1..M4), or ``None``.
    rpm
        (N, 4) measured rotor speed in RPM, or ``None``.
    vbat_v
        (N,) battery voltage in V, or ``None``.
    source
        Which importer built it (``"neural_swarm"``, ``"nanobench"``, ``"imrclab"``, ``"mcap"``, ...).
    vehicle_type
        Vehicle type name in ``params/vehicles.yaml`` (``""``: not known; the samples then
        look the drone id up in the registry).
    """

    name: str
    t_s: np.ndarray
    position_m: np.ndarray
    quaternion_xyzw: np.ndarray
    velocity_mps: np.ndarray
    mass_kg: float
    thrust_n: Optional[np.ndarray] = None
    acceleration_mps2: Optional[np.ndarray] = None
    rotor_thrust_n: Optional[np.ndarray] = None
    rpm: Optional[np.ndarray] = None
    vbat_v: Optional[np.ndarray] = None
    source: str = "unknown"
    vehicle_type: str = ""

    def __post_init__(self) -> None:
        t = _as_array("t_s", self.t_s, (), None)
        n = t.shape[0]
        if n < 2:
            raise DataError(f"FlightData {self.name!r}: expected at least 2 samples, got {n}")
        if np.any(np.diff(t) <= 0):
            k = int(np.flatnonzero(np.diff(t) <= 0)[0])
            raise DataError(f"FlightData {self.name!r}: t_s must be strictly increasing; "
                            f"t_s[{k}]={t[k]} >= t_s[{k + 1}]={t[k + 1]}")
        object.__setattr__(self, "t_s", t)
        for name, tail in (("position_m", (3,)), ("quaternion_xyzw", (4,)), ("velocity_mps", (3,))):
            object.__setattr__(self, name, _as_array(name, getattr(self, name), tail, n))
        norms = np.linalg.norm(self.quaternion_xyzw, axis=1)
        if np.any(norms < 1e-6):
            raise DataError(f"FlightData {self.name!r}: quaternion_xyzw has a zero row "
                            f"(row {int(np.argmin(norms))}); expected unit quaternions")
        for name, tail in (("thrust_n", ()), ("acceleration_mps2", (3,)), ("rotor_thrust_n", (4,)),
                           ("rpm", (4,)), ("vbat_v", ())):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _as_array(name, getattr(self, name), tail, n))
        if not (np.isfinite(self.mass_kg) and self.mass_kg > 0):
            raise DataError(f"FlightData {self.name!r}: mass_kg must be > 0, got {self.mass_kg}")
        object.__setattr__(self, "mass_kg", float(self.mass_kg))

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def rotation(self) -> np.ndarray:
        """(N, 3, 3) rotation matrices body -> world."""
        return quaternion_to_matrix(self.quaternion_xyzw)

    @classmethod
    def from_rotor_speeds(cls, name: str, t_s, position_m, quaternion_xyzw, velocity_mps,
                          rotor_speed_sq_rad2ps2, kf_n_per_rad2ps2: float, mass_kg: float,
                          source: str = "mcap", acceleration_mps2=None, vehicle_type: str = "") -> "FlightData":
        """Build from commanded squared rotor speeds (the project's own MCAP logs).

        Parameters
        ----------
        rotor_speed_sq_rad2ps2
            (N, 4) squared rotor speeds in (rad/s)^2, order M1..M4 (docs/CONVENTIONS.md).
        kf_n_per_rad2ps2
            Thrust coefficient in N/(rad/s)^2: per-rotor thrust = kf * omega^2.
        """
        omega_sq = np.asarray(rotor_speed_sq_rad2ps2, dtype=float)
        if omega_sq.ndim != 2 or omega_sq.shape[1] != 4:
            raise DataError(f"rotor_speed_sq_rad2ps2: expected shape (N, 4), got {omega_sq.shape}")
        if not (np.isfinite(kf_n_per_rad2ps2) and kf_n_per_rad2ps2 > 0):
            raise DataError(f"kf_n_per_rad2ps2 must be > 0, got {kf_n_per_rad2ps2}")
        rotor = kf_n_per_rad2ps2 * omega_sq
        return cls(name=name, t_s=t_s, position_m=position_m, quaternion_xyzw=quaternion_xyzw,
                   velocity_mps=velocity_mps, mass_kg=mass_kg, thrust_n=rotor.sum(axis=1),
                   rotor_thrust_n=rotor, acceleration_mps2=acceleration_mps2, source=source,
                   vehicle_type=vehicle_type)

    def select(self, mask: np.ndarray) -> "FlightData":
        """Return the rows where ``mask`` is true (boolean (N,) or an index array)."""
        fields = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                value = value[mask]
            fields[f.name] = value
        return FlightData(**fields)
