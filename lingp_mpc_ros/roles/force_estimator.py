"""The force-estimator role: interaction-force samples built online, kept, and refitted on demand.

Inputs per drone: odometry (world pose, world velocity), the commanded squared rotor
speeds and the neighbours' measured poses. A sample of drone i at an odometry time t is

    f_a = m dv/dt - m g - R f_u,    d = p_neighbour(t) - p_i(t)

with dv/dt a Savitzky-Golay derivative of the odometry velocity and f_u the believed thrust
kf * omega^2 (commands through the believed rotor lag), exactly as offline
(:mod:`lingp_mpc_ros.flightdata.samples`), so a fit from a live flight equals a fit from its
bag. Neighbour positions come from their pose stream, linearly interpolated; rows where
a neighbour pose is missing (a gap over ``max_gap_s``) are dropped.
"""

from __future__ import annotations

import dataclasses
from typing import Mapping, Optional

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.flightdata.config import FlightDataParams
from lingp_mpc_ros.flightdata.mcap_loader import commanded_rotor_sq_at
from lingp_mpc_ros.flightdata.samples import InteractionSamples, force_samples
from lingp_mpc_ros.flightdata.structure import FlightData
from lingp_mpc_ros.gp.config import GPConfig
from lingp_mpc_ros.gp.regression import FitResult
from lingp_mpc_ros.gp.training import fit_force_model


class _Track:
    """Append-only time series of fixed-width rows."""

    def __init__(self, width: int) -> None:
        self.t: list[float] = []
        self.rows: list[np.ndarray] = []
        self.width = width

    def append(self, t_s: float, row: np.ndarray) -> None:
        row = np.asarray(row, dtype=float).reshape(self.width)
        # Out-of-order or repeated stamps would break the derivative: keep time strictly increasing.
        if self.t and t_s <= self.t[-1]:
            return
        if not np.all(np.isfinite(row)):
            return
        self.t.append(float(t_s))
        self.rows.append(row)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        if not self.t:
            return np.zeros(0), np.zeros((0, self.width))
        return np.asarray(self.t), np.vstack(self.rows)


class ForceEstimatorCore:
    """Keeps the data set of one flight (or several appended) and fits the force GP.

    Parameters
    ----------
    mass_kg, kf_n_per_radps2
        Believed mass (kg) and thrust coefficient (N/(rad/s)^2), e.g. params/mpc.yaml ``model``,
        of every drone not in ``beliefs``.
    motor_tau_s
        Believed rotor-speed lag (s), params/fly.yaml ``estimator.motor_tau_s``.
    flight_params, gp_config
        Sample building (derivative window, gaps) and the GP fit (params/gp.yaml).
    vehicle_types
        Drone id -> vehicle type (params/vehicles.yaml), so the fit has one component per type
        pair; drones not in it are of type ``"*"`` (None: untyped, one shared component).
    beliefs
        Drone id -> its own (mass kg, kf N/(rad/s)^2), e.g. of its vehicle type.
    """

    def __init__(self, mass_kg: float, kf_n_per_radps2: float, motor_tau_s: float,
                 flight_params: Optional[FlightDataParams] = None, gp_config: Optional[GPConfig] = None,
                 vehicle_types: Optional[Mapping[str, str]] = None,
                 beliefs: Optional[Mapping[str, tuple[float, float]]] = None) -> None:
        self.mass_kg = float(mass_kg)
        self.kf = float(kf_n_per_radps2)
        self.motor_tau_s = float(motor_tau_s)
        self.flight_params = flight_params or FlightDataParams()
        self.gp_config = gp_config or GPConfig()
        self.vehicle_types = dict(vehicle_types or {})
        self.beliefs = {d: (float(m), float(k)) for d, (m, k) in (beliefs or {}).items()}
        self.version = 0
        self._odom: dict[str, _Track] = {}
        self._cmd: dict[str, _Track] = {}
        self._pose: dict[str, _Track] = {}

    def add_odometry(self, drone: str, t_s: float, position_m, quaternion_xyzw, velocity_world_mps) -> None:
        """One odometry sample: position (m, world), attitude (x, y, z, w), velocity (m/s, world)."""
        self._odom.setdefault(drone, _Track(10)).append(
            t_s, np.concatenate([np.ravel(position_m), np.ravel(quaternion_xyzw), np.ravel(velocity_world_mps)]))

    def add_command(self, drone: str, t_s: float, omega_sq_rad2_s2) -> None:
        """One motor command (4,) ((rad/s)^2), in force from ``t_s`` until the next."""
        self._cmd.setdefault(drone, _Track(4)).append(t_s, omega_sq_rad2_s2)

    def add_pose(self, drone: str, t_s: float, position_m) -> None:
        """One measured pose of any drone (m, world), stamped when it was true."""
        self._pose.setdefault(drone, _Track(3)).append(t_s, position_m)

    def flight(self, drone: str) -> Optional[FlightData]:
        """The drone's data as :class:`FlightData` (None if it has too little odometry or no commands)."""
        if drone not in self._odom or drone not in self._cmd:
            return None
        t, rows = self._odom[drone].arrays()
        ct, cu = self._cmd[drone].arrays()
        omega_sq, valid = commanded_rotor_sq_at(t, ct, cu, self.motor_tau_s)
        if valid.sum() < 2:
            return None
        mass_kg, kf = self.beliefs.get(drone, (self.mass_kg, self.kf))
        return FlightData.from_rotor_speeds(drone, t[valid], rows[valid, 0:3], rows[valid, 3:7], rows[valid, 7:10],
                                            omega_sq[valid], kf, mass_kg, source="estimator")

    def samples(self) -> InteractionSamples:
        """Interaction samples of every drone with commands against all other posed drones."""
        d_all, f_all, t_all, n_all, nb_all = [], [], [], [], []
        gap = self.flight_params.max_gap_s
        for drone in sorted(self._odom):
            flight = self.flight(drone)
            others = sorted(n for n in self._pose if n != drone)
            if flight is None or not others:
                continue
            fs = force_samples(flight, self.flight_params)
            ok = np.ones(fs.t_s.shape[0], dtype=bool)
            rel = []
            for other in others:
                pt, pp = self._pose[other].arrays()
                idx = np.searchsorted(pt, fs.t_s)
                inside = (idx > 0) & (idx < pt.shape[0])
                lo, hi = np.clip(idx - 1, 0, pt.shape[0] - 1), np.clip(idx, 0, pt.shape[0] - 1)
                ok &= inside & ((pt[hi] - pt[lo]) <= gap)
                pos = np.stack([np.interp(fs.t_s, pt, pp[:, k]) for k in range(3)], axis=1)
                rel.append(pos - fs.position_m)
            if not np.any(ok):
                continue
            d_all.append(np.stack(rel, axis=1)[ok])
            f_all.append(fs.f_a_n[ok])
            t_all.append(fs.t_s[ok])
            n_all.append(np.full(int(ok.sum()), drone, dtype=object))
            nb_all.append(np.tile(np.asarray(others, dtype=object), (int(ok.sum()), 1)))
        if not d_all:
            raise DataError("force estimator: no samples yet (need odometry and commands of a drone and poses of "
                            "a neighbour over the same time)")
        if len({d.shape[1] for d in d_all}) > 1:
            raise DataError(f"force estimator: drones have different neighbour counts {[d.shape[1] for d in d_all]}; "
                            "expected the poses of every drone")
        selves, neighbours = np.concatenate(n_all), np.concatenate(nb_all)
        types = np.vectorize(lambda d: self.vehicle_types.get(d, "*"), otypes=[object])
        return InteractionSamples(np.concatenate(d_all), np.concatenate(f_all), np.concatenate(t_all), selves,
                                  neighbours, types(selves), types(neighbours))

    def refit(self) -> FitResult:
        """Fit the GP on every sample so far; the model gets the next version number (from 1)."""
        result = fit_force_model(self.samples(), self.gp_config)
        self.version += 1
        model = dataclasses.replace(result.model, model_version=self.version)
        return dataclasses.replace(result, model=model)
