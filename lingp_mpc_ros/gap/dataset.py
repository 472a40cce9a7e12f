"""One flight as the diagnosis sees it: per-row states, commands and the nominal-model residual.

The residual of the nominal model (rigid body, thrust from the log's thrust model through the
vehicle type's known motor lag, the log's mass) is ``r = m a_s - R e_z T`` (N, world frame), ``a_s = dv/dt - g`` the specific
acceleration (the logged one where the source has it, else a Savitzky-Golay derivative of
the velocity). It is the one-step-ahead force error: replaying the logged thrust through
the nominal model from the logged state misses ``r dt / m`` of velocity per step.

The known lag: where a log's thrust is the static thrust model of the commanded PWM (sources in
``nominal_lag_sources``), the rotors reach it only through their first-order lag; the registry
states that lag per vehicle type (``motor_tau_s``, params/vehicles.yaml, e.g. the Neural-Swarm
authors' 0.84/0.16 at 100 Hz for a stock CF2.1). A lag the vehicle is known to have is part of the
nominal model, not an unmodelled effect: the ``motor_lag`` candidate then stands for lag beyond it.
Thrust from measured rotor speeds (IMRCLab) or from the simulator's own logs already has it.

Rows are grouped by drone and, within a drone, by gap-free segment in time order, so
effects with memory (motor lag, latency) can run filters along each segment.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Optional, Sequence

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.flightdata import FlightData, FlightDataParams
from lingp_mpc_ros.flightdata.samples import GRAVITY_MPS2, savgol_derivative
from lingp_mpc_ros.flightdata.thrust_models import first_order_lag
from lingp_mpc_ros.gap.config import GapParams
from lingp_mpc_ros.vehicles import load_vehicles

GRAM_N = 9.80665e-3
"""One gram-force in N (residuals are reported in grams)."""


@dataclasses.dataclass(frozen=True)
class GapData:
    """Airborne rows of one flight (one or several drones), world frame, SI units.

    Attributes
    ----------
    names
        Drone names; ``drone`` indexes into them.
    drone, segment
        (N,) drone index and global gap-free segment id of each row.
    t_s
        (N,) time (s, shared origin across the drones of the flight).
    position_m, velocity_mps
        (N, 3) logged position (m) and velocity (m/s).
    rotation
        (N, 3, 3) body -> world.
    thrust_n
        (N,) total thrust of the nominal thrust model (N), through the known motor lag.
    mass_kg
        (N,) nominal mass of the row's drone (kg).
    specific_accel_mps2
        (N, 3) ``dv/dt - g`` (m/s^2).
    residual_n
        (N, 3) nominal-model residual force (N).
    neighbour_d_m
        (N, K, 3) ``p_neighbour - p_self`` for the K other drones (m); K = 0 for one drone.
    height_m
        (N,) height above the ground plane (m).
    vbat_v
        (N,) battery voltage (V), NaN where not logged.
    dt_s
        (N,) time to the next row of the segment (s); the segment's last row repeats the previous step.
    test
        (N,) True for held-out rows.
    sources
        Source of each drone's log (``neural_swarm``, ``sim``, ...).
    vehicle_types
        Vehicle type of each drone (``params/vehicles.yaml``; ``"unknown"`` where the log names none).
    neighbour_drone
        (N, K) drone index of each neighbour slot of ``neighbour_d_m``.
    nominal_lag_s
        Known motor lag (s) of each drone put into the nominal thrust (0: none).
    """

    names: tuple
    drone: np.ndarray
    segment: np.ndarray
    t_s: np.ndarray
    position_m: np.ndarray
    velocity_mps: np.ndarray
    rotation: np.ndarray
    thrust_n: np.ndarray
    mass_kg: np.ndarray
    specific_accel_mps2: np.ndarray
    residual_n: np.ndarray
    neighbour_d_m: np.ndarray
    height_m: np.ndarray
    vbat_v: np.ndarray
    dt_s: np.ndarray
    test: np.ndarray
    sources: tuple
    vehicle_types: tuple
    neighbour_drone: np.ndarray
    nominal_lag_s: tuple = ()

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def body_z(self) -> np.ndarray:
        """(N, 3) body z axis in the world frame."""
        return self.rotation[:, :, 2]

    @property
    def train(self) -> np.ndarray:
        return ~self.test

    def segment_slices(self) -> list[slice]:
        """Contiguous row ranges of each segment (rows are stored segment by segment)."""
        return list(self._segments[0])

    def segment_median_dt_s(self) -> np.ndarray:
        """Median sample step (s) of each segment, in the order of :meth:`segment_slices`."""
        return self._segments[1]

    @functools.cached_property
    def _segments(self) -> tuple:
        # the filters of every candidate fit walk the segments: found once per set of rows (the fields are
        # not reassigned: take() and with_test() build new instances)
        edges = np.flatnonzero(np.diff(self.segment) != 0) + 1
        bounds = np.concatenate([[0], edges, [len(self)]])
        slices = tuple(slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:]))
        return slices, np.array([float(np.median(self.dt_s[sl])) for sl in slices])

    @property
    def row_type(self) -> np.ndarray:
        """(N,) vehicle type name of each row's drone."""
        return np.asarray(self.vehicle_types, dtype=object)[self.drone]

    @property
    def neighbour_type(self) -> np.ndarray:
        """(N, K) vehicle type name of each neighbour."""
        return np.asarray(self.vehicle_types, dtype=object)[self.neighbour_drone]

    def take(self, rows: np.ndarray) -> "GapData":
        """The rows selected by the boolean mask ``rows`` (for per-row computations: segments are cut)."""
        rows = np.asarray(rows, dtype=bool)
        per_row = {f.name: getattr(self, f.name)[rows] for f in dataclasses.fields(self)
                   if f.name not in ("names", "sources", "vehicle_types", "nominal_lag_s")}
        return dataclasses.replace(self, **per_row)

    def with_test(self, test: np.ndarray) -> "GapData":
        """The same rows with another held-out mask."""
        return dataclasses.replace(self, test=np.asarray(test, dtype=bool))


def _interp_neighbour(t: np.ndarray, other: FlightData, max_gap_s: float) -> tuple[np.ndarray, np.ndarray]:
    idx = np.clip(np.searchsorted(other.t_s, t), 1, len(other) - 1)
    ok = (t >= other.t_s[0]) & (t <= other.t_s[-1]) & (other.t_s[idx] - other.t_s[idx - 1] <= max_gap_s)
    pos = np.stack([np.interp(t, other.t_s, other.position_m[:, i]) for i in range(3)], axis=1)
    return pos, ok


@functools.lru_cache(maxsize=None)
def _registry_lag_s(vehicle_type: str) -> float:
    return float(load_vehicles().vehicle(vehicle_type).motor_tau_s)


def known_motor_lag_s(flight: FlightData, params: GapParams, fd_params: FlightDataParams) -> float:
    """The motor lag (s) the nominal model puts on ``flight``'s thrust (0 where its thrust already has it).

    The vehicle type's ``motor_tau_s`` (params/vehicles.yaml) for sources in ``nominal_lag_sources``,
    unless the importer already lagged the thrust (``neural_swarm_motor_lag_s``).
    """
    if flight.source not in params.nominal_lag_sources or not flight.vehicle_type:
        return 0.0
    if flight.source == "neural_swarm" and fd_params.neural_swarm_motor_lag_s > 0:
        return 0.0
    return _registry_lag_s(flight.vehicle_type)


def block_split(t_s: np.ndarray, block_s: float, test_fraction: float, seed: int) -> np.ndarray:
    """Held-out mask: time blocks of ``block_s`` seconds, a seeded ``test_fraction`` of them (at least one)."""
    block = np.floor((t_s - t_s.min()) / block_s).astype(int)
    ids = np.unique(block)
    rng = np.random.default_rng(seed)
    n_test = max(1, int(round(test_fraction * ids.size)))
    if ids.size > 1:
        n_test = min(n_test, ids.size - 1)
    chosen = rng.choice(ids, size=n_test, replace=False)
    return np.isin(block, chosen)


def build_gap_data(flights: Sequence[FlightData], params: Optional[GapParams] = None,
                   fd_params: Optional[FlightDataParams] = None, t_origin_s: Optional[float] = None) -> GapData:
    """Residual rows of one flight.

    Parameters
    ----------
    flights
        Every drone of one flight, on a shared clock (several drones: neighbours are the others).
    params, fd_params
        Diagnosis and flight-data parameters (derivative window, gap length).
    t_origin_s
        Time origin subtracted from ``t_s`` (default: the earliest sample of the flight).
    """
    params = params or GapParams()
    fd_params = fd_params or FlightDataParams()
    if not flights:
        raise DataError("build_gap_data: no flights given")
    names = tuple(f.name for f in flights)
    if len(set(names)) != len(names):
        raise DataError(f"build_gap_data: drone names must be unique, got {list(names)}")
    t0 = min(float(f.t_s[0]) for f in flights) if t_origin_s is None else float(t_origin_s)
    parts: list[dict] = []
    lags: list[float] = []
    seg_base = 0
    for i, fl in enumerate(flights):
        if fl.thrust_n is None:
            raise DataError(f"build_gap_data: flight {fl.name!r} ({fl.source}) has no thrust; a thrust model is needed")
        lags.append(known_motor_lag_s(fl, params, fd_params))
        # over the whole log, ground rows included: the motors spin through them too
        thrust = first_order_lag(fl.thrust_n, fl.t_s, lags[-1])
        if fl.acceleration_mps2 is not None and fd_params.acceleration_source != "savgol":
            spec = np.asarray(fl.acceleration_mps2)
            valid = np.ones(len(fl), dtype=bool)
        else:
            dvdt, valid = savgol_derivative(fl.t_s, fl.velocity_mps, fd_params.savgol_window_s,
                                            int(fd_params.savgol_polyorder), fd_params.max_gap_s)
            spec = dvdt - GRAVITY_MPS2
        rot = fl.rotation
        resid = fl.mass_kg * spec - rot[:, :, 2] * thrust[:, None]
        weight = fl.mass_kg * 9.81
        keep = valid & (thrust > params.min_thrust_fraction * weight)
        keep &= fl.position_m[:, 2] - params.ground_z_of(fl.source) > params.min_height_m
        keep &= np.nan_to_num(resid[:, 2], nan=np.inf) < params.max_contact_fraction * weight
        rel, ok = [], np.ones(len(fl), dtype=bool)
        others = [j for j in range(len(flights)) if j != i]
        for j, other in enumerate(flights):
            if j != i:
                pos, valid_j = _interp_neighbour(fl.t_s, other, fd_params.max_gap_s)
                rel.append(pos - fl.position_m)
                ok &= valid_j
        keep &= ok
        d = np.stack(rel, axis=1) if rel else np.zeros((len(fl), 0, 3))
        # segments: gap-free runs of kept rows
        seg_id = np.full(len(fl), -1)
        idx = np.flatnonzero(keep)
        if idx.size < 2:
            continue
        run_break = np.flatnonzero((np.diff(idx) > 1) | (np.diff(fl.t_s[idx]) > fd_params.max_gap_s)) + 1
        for s, part in enumerate(np.split(idx, run_break)):
            seg_id[part] = seg_base + s
        seg_base += len(run_break) + 1
        t = fl.t_s[idx]
        seg = seg_id[idx]
        dt = np.empty(idx.size)
        dt[:-1] = np.diff(t)
        last = np.concatenate([seg[1:] != seg[:-1], [True]])
        dt[last] = np.nan
        # last row of a segment: use the previous step (rows are regularly sampled within a segment)
        dt = np.where(np.isnan(dt), np.roll(np.where(np.isnan(dt), np.median(np.diff(t)), dt), 1), dt)
        vbat = fl.vbat_v[idx] if fl.vbat_v is not None else np.full(idx.size, np.nan)
        parts.append(dict(drone=np.full(idx.size, i), segment=seg, t_s=t - t0, position_m=fl.position_m[idx],
                          velocity_mps=fl.velocity_mps[idx], rotation=rot[idx], thrust_n=thrust[idx],
                          mass_kg=np.full(idx.size, fl.mass_kg), specific_accel_mps2=spec[idx],
                          residual_n=resid[idx], neighbour_d_m=d[idx],
                          height_m=fl.position_m[idx, 2] - params.ground_z_of(fl.source), vbat_v=vbat, dt_s=dt,
                          neighbour_drone=np.tile(np.asarray(others, dtype=int), (idx.size, 1))))
    if not parts:
        raise DataError(f"build_gap_data: no airborne rows in flights {list(names)} "
                        f"(thrust > {params.min_thrust_fraction} m g with a valid derivative)")
    cat = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    test = block_split(cat["t_s"], params.split_block_s, params.test_fraction, params.seed)
    return GapData(names=names, test=test, sources=tuple(f.source for f in flights),
                   vehicle_types=tuple(f.vehicle_type or "unknown" for f in flights), nominal_lag_s=tuple(lags), **cat)
