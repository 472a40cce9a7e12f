"""Force samples and interaction samples from flight data.

``f_a = m dv/dt - m g - R f_u`` (world frame, N) with g = (0, 0, -9.81) m/s^2 and
f_u = (0, 0, thrust) in the body frame. ``dv/dt`` is the source's trusted acceleration if
it has one (Neural-Swarm), else a Savitzky-Golay derivative of the velocity computed per
gap-free segment (a window of ``savgol_window_s``, order ``savgol_polyorder``: at 100 Hz,
9 samples, which keeps the ~0.3 s downwash passes while removing the sample-to-sample
noise that a finite difference amplifies).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
from scipy.signal import savgol_filter

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.flightdata.config import FlightDataParams
from lingp_mpc_ros.flightdata.structure import FlightData

GRAVITY_MPS2 = np.array([0.0, 0.0, -9.81])


@dataclasses.dataclass(frozen=True)
class ForceSamples:
    """Residual force of one drone at its own sample times.

    Attributes
    ----------
    name
        The drone.
    t_s
        (N,) times in s (rows dropped where no derivative was available).
    position_m
        (N, 3) world position in m.
    f_a_n
        (N, 3) residual (interaction + unmodelled) force in N, world frame.
    method
        ``"logged"`` or ``"savgol"``: how dv/dt was obtained.
    """

    name: str
    t_s: np.ndarray
    position_m: np.ndarray
    f_a_n: np.ndarray
    method: str


#: Type and name of a neighbour slot without a neighbour (padding), and of a drone whose type is not known.
PADDING = ""
ANY = "*"


def _object_column(value, shape: tuple[int, ...], name: str, fill: str = PADDING) -> np.ndarray:
    if value is None:
        return np.full(shape, fill, dtype=object)
    arr = np.asarray(value, dtype=object)
    if arr.shape != shape:
        raise DataError(f"InteractionSamples.{name}: expected shape {shape}, got {arr.shape}")
    return arr


@dataclasses.dataclass(frozen=True)
class InteractionSamples:
    """Inputs ``d = p_neighbour - p_self`` and targets ``f_a`` of self, stacked over selves.

    Every attribute is row-aligned (N rows). Rows have 0..K neighbours within the
    interaction radius; a row with fewer than K is padded with NaN in ``d_m`` and ``""``
    in ``neighbour_name`` and ``neighbour_type`` (:attr:`mask`: the real slots).

    Attributes
    ----------
    d_m
        (N, K, 3) relative positions of the neighbours in m, world frame, NaN = padding. The
        force model is ``f_a = sum_k phi(d_m[:, k])`` over real slots: their order is irrelevant
        (real slots come first, in the order of the neighbours' names).
    f_a_n
        (N, 3) residual force on self in N, world frame.
    t_s
        (N,) time of each row in s (on its flight's own time axis).
    self_name
        (N,) drone id the row is about.
    neighbour_name
        (N, K) drone id of each slot (``""`` = padding).
    self_type, neighbour_type
        (N,) and (N, K) vehicle type names of ``params/vehicles.yaml`` (``""`` = padding,
        ``"*"`` = not known, e.g. samples built by a caller that has no types).
    flight
        (N,) label of the flight the row comes from (for held-out splits by flight).
    """

    d_m: np.ndarray
    f_a_n: np.ndarray
    t_s: np.ndarray
    self_name: np.ndarray
    neighbour_name: Optional[np.ndarray] = None
    self_type: Optional[np.ndarray] = None
    neighbour_type: Optional[np.ndarray] = None
    flight: Optional[np.ndarray] = None

    def __post_init__(self) -> None:
        d = np.asarray(self.d_m, dtype=float)
        if d.ndim != 3 or d.shape[2] != 3:
            raise DataError(f"InteractionSamples.d_m: expected shape (N, K, 3), got {d.shape}")
        n, k = d.shape[:2]
        for name, tail in (("f_a_n", (3,)), ("t_s", ()), ("self_name", ())):
            shape = np.shape(getattr(self, name))
            if shape != (n, *tail):
                raise DataError(f"InteractionSamples.{name}: expected shape {(n, *tail)}, got {shape}")
        real = np.all(np.isfinite(d), axis=2)
        # Samples built without names or types (e.g. the live estimator): real slots are "*" (any).
        slot_fill = np.where(real, ANY, PADDING).astype(object)
        object.__setattr__(self, "d_m", d)
        for name in ("neighbour_name", "neighbour_type"):
            value = getattr(self, name)
            object.__setattr__(self, name, slot_fill.copy() if value is None else _object_column(value, (n, k), name))
        object.__setattr__(self, "self_type", _object_column(self.self_type, (n,), "self_type", ANY))
        object.__setattr__(self, "flight", _object_column(self.flight, (n,), "flight", ""))
        named = self.neighbour_name != PADDING
        if not np.array_equal(named, real):
            row = int(np.flatnonzero(np.any(named != real, axis=1))[0])
            raise DataError(f"InteractionSamples row {row}: neighbour_name {list(self.neighbour_name[row])} does not "
                            f"match the finite slots of d_m {d[row].tolist()} (padding is NaN and \"\")")

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def mask(self) -> np.ndarray:
        """(N, K) bool: the slot holds a real neighbour (not padding)."""
        return self.neighbour_name != PADDING

    @property
    def pair_d_m(self) -> np.ndarray:
        """(N, 3) relative position for a two-drone flight (K = 1, every row with its neighbour)."""
        if self.d_m.shape[1] != 1:
            raise DataError(f"pair_d_m: samples have K={self.d_m.shape[1]} neighbours, expected 1")
        if not np.all(self.mask):
            raise DataError(f"pair_d_m: {int((~self.mask).sum())} rows have no neighbour within the interaction "
                            "radius; select the rows with one first (samples.select(samples.mask[:, 0]))")
        return self.d_m[:, 0, :]

    def select(self, mask: np.ndarray) -> "InteractionSamples":
        """Rows where ``mask`` is true (boolean (N,) or index array); K is kept."""
        return InteractionSamples(self.d_m[mask], self.f_a_n[mask], self.t_s[mask], self.self_name[mask],
                                  self.neighbour_name[mask], self.self_type[mask], self.neighbour_type[mask],
                                  self.flight[mask])


def concatenate_samples(parts: Sequence[InteractionSamples]) -> InteractionSamples:
    """Stack sample sets row-wise, padding each to the largest K among them."""
    if not parts:
        raise DataError("concatenate_samples: no sample sets given")
    k = max(p.d_m.shape[1] for p in parts)

    def pad(arr: np.ndarray, fill) -> np.ndarray:
        width = [(0, 0), (0, k - arr.shape[1])] + [(0, 0)] * (arr.ndim - 2)
        return np.pad(arr, width, constant_values=fill)

    return InteractionSamples(
        np.concatenate([pad(p.d_m, np.nan) for p in parts]), np.concatenate([p.f_a_n for p in parts]),
        np.concatenate([p.t_s for p in parts]), np.concatenate([p.self_name for p in parts]),
        np.concatenate([pad(p.neighbour_name, PADDING) for p in parts]),
        np.concatenate([p.self_type for p in parts]),
        np.concatenate([pad(p.neighbour_type, PADDING) for p in parts]),
        np.concatenate([p.flight for p in parts]))


def segments(t_s: np.ndarray, max_gap_s: float) -> list[slice]:
    """Slices of ``t_s`` without a step longer than ``max_gap_s``."""
    breaks = np.flatnonzero(np.diff(t_s) > max_gap_s) + 1
    edges = np.concatenate([[0], breaks, [t_s.shape[0]]])
    return [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def savgol_derivative(t_s: np.ndarray, values: np.ndarray, window_s: float, polyorder: int,
                      max_gap_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Savitzky-Golay first derivative along axis 0, per gap-free segment.

    Returns
    -------
    derivative, valid
        (N, ...) derivative in units/s (NaN where invalid) and the (N,) mask of rows whose
        segment was long enough for the window.
    """
    out = np.full(values.shape, np.nan)
    valid = np.zeros(t_s.shape[0], dtype=bool)
    for seg in segments(t_s, max_gap_s):
        ts = t_s[seg]
        if ts.shape[0] < 2:
            continue
        dt = float(np.median(np.diff(ts)))
        window = max(int(round(window_s / dt)) | 1, polyorder + 2 | 1)
        if ts.shape[0] < window:
            continue
        out[seg] = savgol_filter(values[seg], window, polyorder, deriv=1, delta=dt, axis=0)
        valid[seg] = True
    return out, valid


def force_samples(flight: FlightData, params: Optional[FlightDataParams] = None) -> ForceSamples:
    """Residual force ``f_a = m dv/dt - m g - R f_u`` of one drone (world frame, N)."""
    params = params or FlightDataParams()
    if flight.thrust_n is None:
        raise DataError(f"force_samples: flight {flight.name!r} ({flight.source}) has no thrust_n; "
                        "a thrust model is needed for f_a")
    mode = params.acceleration_source
    if mode == "logged" and flight.acceleration_mps2 is None:
        raise DataError(f"force_samples: acceleration_source='logged' but flight {flight.name!r} "
                        f"({flight.source}) has no trusted acceleration")
    if mode != "savgol" and flight.acceleration_mps2 is not None:
        # logged acceleration already includes the gravity reaction: it equals dv/dt - g.
        specific = flight.acceleration_mps2
        valid = np.ones(len(flight), dtype=bool)
        method = "logged"
    else:
        dvdt, valid = savgol_derivative(flight.t_s, flight.velocity_mps, params.savgol_window_s,
                                        int(params.savgol_polyorder), params.max_gap_s)
        specific = dvdt - GRAVITY_MPS2
        method = "savgol"
    body_z = flight.rotation[:, :, 2]
    f_a = flight.mass_kg * specific - body_z * flight.thrust_n[:, None]
    return ForceSamples(flight.name, flight.t_s[valid], flight.position_m[valid], f_a[valid], method)


def _interp_position(t_query: np.ndarray, t_s: np.ndarray, position_m: np.ndarray,
                     max_gap_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation of a position track, invalid outside it or across a gap."""
    idx = np.searchsorted(t_s, t_query)
    inside = (idx > 0) & (idx < t_s.shape[0])
    exact = (idx < t_s.shape[0]) & (t_s[np.minimum(idx, t_s.shape[0] - 1)] == t_query)
    lo = np.clip(idx - 1, 0, t_s.shape[0] - 1)
    hi = np.clip(idx, 0, t_s.shape[0] - 1)
    gap_ok = (t_s[hi] - t_s[lo]) <= max_gap_s
    valid = (inside & gap_ok) | exact
    pos = np.stack([np.interp(t_query, t_s, position_m[:, i]) for i in range(3)], axis=1)
    return pos, valid


def time_spans(flights: Sequence[FlightData], files: Optional[Sequence[str]] = None) -> str:
    """``"cf50 [0.00, 64.01] s, ..."`` (with ``files``: ``"a_cf50.csv (cf50) [0.00, 64.01] s, ..."``),
    the time span of each drone, for error messages."""
    labels = ([f.name for f in flights] if files is None
              else [f"{Path(p).name} ({f.name})" for p, f in zip(files, flights)])
    return ", ".join(f"{label} [{f.t_s[0]:.2f}, {f.t_s[-1]:.2f}] s" for label, f in zip(labels, flights))


def _vehicle_type(flight: FlightData, registry) -> str:
    if flight.vehicle_type:
        return flight.vehicle_type
    if registry is None:
        from lingp_mpc_ros.vehicles import load_vehicles

        registry = load_vehicles()
    return registry.type_name_of(flight.name)


def interaction_samples(flights: Sequence[FlightData], params: Optional[FlightDataParams] = None,
                        registry=None, selves: Optional[Sequence[str]] = None,
                        flight_label: str = "") -> InteractionSamples:
    """Interaction samples of a multi-drone flight: every drone is "self" in turn.

    Which drone is lower follows from the data (the sign of ``d_z``), not from the order of
    ``flights``: each drone contributes rows with its own force as target; selves and their
    neighbours are taken in the order of their names, so permuting ``flights`` changes nothing.
    A neighbour farther than ``params.interaction_radius_m`` (Euclidean, m) is left out of the
    row (padding); a row is kept only where every other drone's position is known.

    Parameters
    ----------
    flights
        Two or more drones of the same flight, on a shared time axis.
    registry
        :class:`~lingp_mpc_ros.vehicles.VehicleRegistry` for drones whose ``vehicle_type`` is
        empty (default: ``params/vehicles.yaml``); an id it lacks raises
        :class:`~lingp_mpc_ros.vehicles.UnknownVehicleError`.
    selves
        Restrict the targets to these drone names (default: all).
    flight_label
        Written to every row's ``flight``.
    """
    params = params or FlightDataParams()
    if len(flights) < 2:
        raise DataError(f"interaction_samples: expected at least 2 drones of one flight, got {len(flights)}")
    names = [f.name for f in flights]
    if len(set(names)) != len(names):
        raise DataError(f"interaction_samples: drone names must be unique within a flight, got {names}")
    ordered = sorted(flights, key=lambda f: f.name)
    kinds = {f.name: _vehicle_type(f, registry) for f in ordered}
    parts = []
    for me in ordered:
        if selves is not None and me.name not in selves:
            continue
        fs = force_samples(me, params)
        others = [f for f in ordered if f.name != me.name]
        ok = np.ones(fs.t_s.shape[0], dtype=bool)
        rel = []
        for other in others:
            pos, valid = _interp_position(fs.t_s, other.t_s, other.position_m, params.max_gap_s)
            rel.append(pos - fs.position_m)
            ok &= valid
        if not np.any(ok):
            continue
        d = np.stack(rel, axis=1)[ok]
        near = np.linalg.norm(d, axis=2) <= params.interaction_radius_m
        # Real slots first, in name order: a stable sort of "not near" keeps the name order.
        order = np.argsort(~near, axis=1, kind="stable")
        near = np.take_along_axis(near, order, axis=1)
        d = np.where(near[:, :, None], np.take_along_axis(d, order[:, :, None], axis=1), np.nan)
        other_names = np.array([o.name for o in others], dtype=object)[order]
        other_types = np.array([kinds[o.name] for o in others], dtype=object)[order]
        rows = int(ok.sum())
        parts.append(InteractionSamples(
            d, fs.f_a_n[ok], fs.t_s[ok], np.full(rows, me.name, dtype=object),
            np.where(near, other_names, PADDING), np.full(rows, kinds[me.name], dtype=object),
            np.where(near, other_types, PADDING), np.full(rows, flight_label, dtype=object)))
    if not parts:
        raise DataError(f"interaction_samples: drones {time_spans(ordered)} have no overlapping time "
                        f"(max_gap_s={params.max_gap_s})")
    samples = concatenate_samples(parts)
    # K is the largest number of neighbours any row has: drop slots that are padding in every row.
    k = int(samples.mask.sum(axis=1).max()) if len(samples) else 0
    return InteractionSamples(samples.d_m[:, :k], samples.f_a_n, samples.t_s, samples.self_name,
                              samples.neighbour_name[:, :k], samples.self_type, samples.neighbour_type[:, :k],
                              samples.flight)
