"""Fitted effects in the simulator: external-force hooks for SwarmSim, and tracking re-runs.

This is wiring between the diagnosis and ``sim_bridge`` (imported lazily, never by the core
modules): each fitted effect becomes a callable ``(t_s, SwarmState) -> (N, 3)`` registered
with :meth:`sim_bridge.swarm_sim.SwarmSim.add_external_force`. Effects with memory keep their
state in the hook (motor lag filters the thrust it sees). Mocap latency is a measurement
effect, not a force: it is not added to the simulation.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable, Mapping, Optional, Sequence

import numpy as np

from lingp_mpc_ros.gap.dataset import GapData
from lingp_mpc_ros.gap.effects import FittedEffect
from lingp_mpc_ros.rotation import quaternion_to_matrix

MEASUREMENT_EFFECTS = ("mocap_latency",)


@dataclasses.dataclass(frozen=True)
class Reference:
    """A tracked reference of one drone: times (s, flight clock), positions (m) and optional velocities (m/s)."""

    t_s: np.ndarray
    position_m: np.ndarray
    velocity_mps: Optional[np.ndarray] = None

    def at(self, t: float) -> tuple[np.ndarray, Optional[np.ndarray]]:
        p = np.array([np.interp(t, self.t_s, self.position_m[:, i]) for i in range(3)])
        v = None
        if self.velocity_mps is not None:
            v = np.array([np.interp(t, self.t_s, self.velocity_mps[:, i]) for i in range(3)])
        return p, v


class _SwarmRows:
    """The swarm's state now as diagnosis rows (one per drone); what does not change is built once."""

    def __init__(self, mass_kg: np.ndarray, ground_z_m: float, vehicle_types: Sequence[str]) -> None:
        n = mass_kg.size
        self._others = np.array([[j for j in range(n) if j != i] for i in range(n)], dtype=int).reshape(n, n - 1)
        self._mass, self._ground_z_m = mass_kg, ground_z_m
        self._fixed = dict(drone=np.arange(n), segment=np.arange(n), mass_kg=mass_kg, residual_n=np.zeros((n, 3)),
                           vbat_v=np.full(n, np.nan), dt_s=np.full(n, 0.01), test=np.zeros(n, dtype=bool),
                           sources=("sim",) * n, vehicle_types=tuple(vehicle_types), neighbour_drone=self._others)

    def __call__(self, state, thrust_n: np.ndarray) -> GapData:
        pos = np.asarray(state.position_m, dtype=float)
        rot = quaternion_to_matrix(np.asarray(state.quaternion_xyzw, dtype=float))
        return GapData(names=tuple(state.names), t_s=np.full(pos.shape[0], state.t_s), position_m=pos,
                       velocity_mps=np.asarray(state.velocity_mps, dtype=float), rotation=rot, thrust_n=thrust_n,
                       specific_accel_mps2=rot[:, :, 2] * (thrust_n / self._mass)[:, None],
                       neighbour_d_m=pos[self._others] - pos[:, None, :], height_m=pos[:, 2] - self._ground_z_m,
                       **self._fixed)


def effect_hook(fitted: FittedEffect, thrust_of: Callable[[], np.ndarray], mass_kg: np.ndarray,
                physics_dt_s: float, ground_z_m: float = 0.0,
                vehicle_types: Optional[Sequence[str]] = None) -> Callable:
    """A SwarmSim external force for one fitted effect (see :func:`effects_hook`)."""
    return effects_hook([fitted], thrust_of, mass_kg, physics_dt_s, ground_z_m, vehicle_types)


def effects_hook(fitted: Sequence[FittedEffect], thrust_of: Callable[[], np.ndarray], mass_kg: np.ndarray,
                 physics_dt_s: float, ground_z_m: float = 0.0,
                 vehicle_types: Optional[Sequence[str]] = None) -> Callable:
    """One SwarmSim external force: the sum of the fitted effects' forces.

    The swarm's state is turned into rows once per physics step for all effects (the re-run's
    cost is per-call overhead at two or three drones, not arithmetic).

    Parameters
    ----------
    fitted
        Force effects (measurement effects such as mocap latency are the caller's to leave out).
    thrust_of
        Callable returning the current (N,) total rotor thrust (N) of every drone.
    mass_kg
        (N,) nominal masses (kg).
    physics_dt_s
        The simulator's physics step (s): the hook is called once per step.
    vehicle_types
        (N,) vehicle type of every drone (type-pair effects such as downwash need them; default ``"unknown"``).
    """
    mass = np.asarray(mass_kg, dtype=float)
    types = tuple(vehicle_types) if vehicle_types is not None else ("unknown",) * mass.size
    forces = [_lag_force(f, physics_dt_s) if f.name == "motor_lag" else f.predict for f in fitted]
    rows = _SwarmRows(mass, ground_z_m, types)

    def hook(t_s, swarm):
        data = rows(swarm, np.asarray(thrust_of(), dtype=float))
        return sum(force(data) for force in forces)

    return hook


def _lag_force(fitted: FittedEffect, physics_dt_s: float) -> Callable[[GapData], np.ndarray]:
    """Motor lag with memory: gain (lagged - thrust) along body z, the lagged thrust filtered step by step."""
    tau = float(fitted.shape[0])
    gain = float(fitted.gains[0])
    alpha = math.exp(-physics_dt_s / tau)
    state = {"lagged": None}

    def force(data: GapData) -> np.ndarray:
        thrust = data.thrust_n
        if state["lagged"] is None:
            state["lagged"] = thrust.copy()
        out = data.body_z * (gain * (state["lagged"] - thrust))[:, None]
        state["lagged"] = alpha * state["lagged"] + (1.0 - alpha) * thrust
        return out

    return force


class TrackingRerun:
    """Re-runs of a tracked flight in one simulator (reset between runs), one call per set of effects.

    The references and the logged positions are sampled at the re-run's control instants once.

    Parameters
    ----------
    config
        A ``sim_bridge`` SimConfig of the nominal simulation (its drones in the order of ``references``).
    flights_positions
        Drone name -> (t_s (M,), position_m (M, 3)) of the logged flight (flight clock).
    references
        Drone name -> :class:`Reference`; the i-th entry flies as the config's i-th drone.
    t_span_s
        (start, end) of the re-run on the flight clock.
    """

    def __init__(self, config, flights_positions: Mapping[str, tuple], references: Mapping[str, Reference],
                 t_span_s: tuple, seed: int = 0) -> None:
        names = list(references)
        self._config, self._seed = config, seed
        self._sim_names = list(config.drone_names)[: len(names)]
        t0, t1 = t_span_s
        steps = int((t1 - t0) / config.control_dt_s)
        # command of step k at t0 + k dt; its result is compared with the log at t0 + (k + 1) dt
        t_cmd = t0 + np.arange(steps) * config.control_dt_s
        t_res = t_cmd + config.control_dt_s
        self._setpoints = []
        for n in names:
            ref = references[n]
            p = _interp_rows(t_cmd, ref.t_s, ref.position_m)
            v = _interp_rows(t_cmd, ref.t_s, ref.velocity_mps) if ref.velocity_mps is not None else None
            self._setpoints.append((p, v))
        self._logged, self._inside = [], []
        for n in names:
            tl, pl = flights_positions[n]
            self._logged.append(_interp_rows(t_res, tl, pl))
            self._inside.append((t_res >= tl[0]) & (t_res <= tl[-1]))
        self._start = {sn: tuple(float(c) for c in _interp_rows(np.array([t0]), *flights_positions[n])[0])
                       for sn, n in zip(self._sim_names, names)}
        self._steps = steps
        self._sim = None
        self._flown: dict = {}

    def __call__(self, fitted: Sequence[FittedEffect]) -> float:
        """RMS distance (m) between simulated and logged positions with ``fitted`` as external forces.

        A set of force effects flown before is not flown again (measurement effects change nothing).
        """
        forces = [f for f in fitted if f.name not in MEASUREMENT_EFFECTS]
        key = tuple(sorted(id(f) for f in forces))
        if key not in self._flown:
            self._flown[key] = self._fly(forces)
        return self._flown[key]

    def _fly(self, forces: Sequence[FittedEffect]) -> float:
        from sim_bridge.commands import SetpointCommand
        from sim_bridge.swarm_sim import Scenario, SwarmSim

        config = self._config
        if self._sim is None:
            self._sim = SwarmSim(config)
        sim = self._sim
        for name in sim.external_forces:
            sim.remove_external_force(name)
        sim.reset(Scenario(start_position_m=self._start, hover_start=True), seed=self._seed)
        if forces:
            kf = np.array([d.params.kf_n_per_radps2 for d in config.drones])
            mass = np.array([d.params.mass_kg for d in config.drones])
            sim.add_external_force("gap_effects", effects_hook(
                forces, lambda: kf * np.sum(sim.rotor_speed_radps ** 2, axis=1), mass, config.physics_dt_s,
                vehicle_types=[d.vehicle_type for d in config.drones]))
        sq, count = 0.0, 0
        for k in range(self._steps):
            cmds = {sn: SetpointCommand(p[k], None if v is None else v[k])
                    for sn, (p, v) in zip(self._sim_names, self._setpoints)}
            res = sim.step(cmds)
            for i, (logged, inside) in enumerate(zip(self._logged, self._inside)):
                if inside[k]:
                    sq += float(np.sum((res.states.position_m[i] - logged[k]) ** 2))
                    count += 1
        return math.sqrt(sq / max(count, 1))

    def close(self) -> None:
        if self._sim is not None:
            self._sim.close()
            self._sim = None


def sim_tracking_rms(config, flights_positions: Mapping[str, tuple], references: Mapping[str, Reference],
                     fitted: Sequence[FittedEffect], t_span_s: tuple, seed: int = 0) -> float:
    """RMS distance (m) between simulated and logged positions when the sim tracks the logged references
    with ``fitted`` as external forces (one :class:`TrackingRerun`; measurement effects are skipped)."""
    rerun = TrackingRerun(config, flights_positions, references, t_span_s, seed)
    try:
        return rerun(fitted)
    finally:
        rerun.close()


def _interp_rows(t: np.ndarray, t_log: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(len(t), C) values of the (M, C) series at times ``t`` (linear, held at the ends)."""
    return np.stack([np.interp(t, t_log, values[:, c]) for c in range(values.shape[1])], axis=1)
