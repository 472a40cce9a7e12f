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
    """The swarm's state now as diagnosis rows (one per drone); what does not change is built once.

    ``group`` (N,) names the copy of the swarm each drone belongs to (:class:`TrackingRerun` flies
    several copies in one world): a drone's neighbours are the other drones of its copy.
    """

    def __init__(self, mass_kg: np.ndarray, ground_z_m: float, vehicle_types: Sequence[str],
                 group: Optional[np.ndarray] = None) -> None:
        n = mass_kg.size
        group = np.zeros(n, dtype=int) if group is None else np.asarray(group, dtype=int)
        others = [[j for j in range(n) if j != i and group[j] == group[i]] for i in range(n)]
        self._others = np.array(others, dtype=int).reshape(n, len(others[0]))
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
    """A SwarmSim external force for one fitted effect on one swarm (see :func:`copies_hook`)."""
    mass = np.asarray(mass_kg, dtype=float)
    return copies_hook([[fitted]], np.zeros(mass.size, dtype=int), thrust_of, mass, physics_dt_s, ground_z_m,
                       vehicle_types)


def copies_hook(sets: Sequence[Sequence[FittedEffect]], group: np.ndarray, thrust_of: Callable[[], np.ndarray],
                mass_kg: np.ndarray, physics_dt_s: float, ground_z_m: float = 0.0,
                vehicle_types: Optional[Sequence[str]] = None) -> Callable:
    """One SwarmSim external force for copies of a swarm in one world: copy c feels the effects ``sets[c]``.

    The swarm's state is turned into rows once per physics step for all effects (the re-run's
    cost is per-call overhead at a few drones, not arithmetic).

    Parameters
    ----------
    sets
        Per copy, its force effects (measurement effects such as mocap latency are the caller's to leave out).
    group
        (N,) copy index of every drone; a drone's neighbours are the other drones of its copy.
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
    group = np.asarray(group, dtype=int)
    types = tuple(vehicle_types) if vehicle_types is not None else ("unknown",) * mass.size
    # each distinct effect runs once per step on every row (its filter state per row) and acts on the rows of
    # the copies that have it: the first-ranked effect alone and all effects share the first one's evaluation
    acts: dict = {}
    for c, fitted in enumerate(sets):
        for f in fitted:
            acts.setdefault(id(f), [f, np.zeros(mass.size, dtype=bool)])[1] |= group == c
    forces = [(mine[:, None], _lag_force(f, physics_dt_s) if f.name == "motor_lag" else f.predict)
              for f, mine in acts.values()]
    rows = _SwarmRows(mass, ground_z_m, types, group)

    def hook(t_s, swarm):
        data = rows(swarm, np.asarray(thrust_of(), dtype=float))
        out = np.zeros((mass.size, 3))
        for mine, force in forces:
            out += np.where(mine, force(data), 0.0)
        return out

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
    """Re-runs of a tracked flight: every set of effects asked for at once flies in one simulation.

    Each set flies its own copy of the swarm, the copies ``copy_spacing_m`` apart along x in one
    PyBullet world: the re-run's simulation has no random parts (effects and noise off) and no force
    between copies (the fitted effects see only the drones of their own copy, and the world's
    contacts only the ground), so copy c flies what a run of its own would, to the rounding of
    positions ``c copy_spacing_m`` from the origin; one world costs the per-step overhead once
    instead of once per run. The references and the logged positions are sampled at the re-run's
    control instants once.

    Parameters
    ----------
    config
        A ``sim_bridge`` SimConfig of the nominal simulation (its drones in the order of ``references``),
        with the simulator's effects and noise off (``sim_bridge.config.all_effects_off``, as the CLI's):
        the copies then fly what separate runs would.
    flights_positions
        Drone name -> (t_s (M,), position_m (M, 3)) of the logged flight (flight clock).
    references
        Drone name -> :class:`Reference`; the i-th entry flies as the config's i-th drone.
    t_span_s
        (start, end) of the re-run on the flight clock.
    copy_spacing_m
        Distance (m) between the copies of the swarm along x.
    """

    def __init__(self, config, flights_positions: Mapping[str, tuple], references: Mapping[str, Reference],
                 t_span_s: tuple, seed: int = 0, copy_spacing_m: float = 100.0) -> None:
        names = list(references)
        self._config, self._seed, self._spacing_m = config, seed, float(copy_spacing_m)
        self._drones = tuple(config.drones)[: len(names)]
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
        self._logged = np.stack([_interp_rows(t_res, *flights_positions[n]) for n in names], axis=1)  # (K, n, 3)
        self._inside = np.stack([(t_res >= flights_positions[n][0][0]) & (t_res <= flights_positions[n][0][-1])
                                 for n in names], axis=1)
        self._start = np.stack([_interp_rows(np.array([t0]), *flights_positions[n])[0] for n in names])
        self._steps = steps
        self._flown: dict = {}

    def fly(self, sets: Sequence[Sequence[FittedEffect]]) -> list[float]:
        """Per set of effects, the RMS distance (m) between simulated and logged positions with it as external forces.

        A set of force effects flown before is not flown again (measurement effects change nothing).
        """
        forces = [[f for f in fitted if f.name not in MEASUREMENT_EFFECTS] for fitted in sets]
        keys = [tuple(sorted(id(f) for f in fs)) for fs in forces]
        new = {}
        for key, fs in zip(keys, forces):
            if key not in self._flown:
                new.setdefault(key, fs)
        if new:
            self._flown.update(zip(new, self._fly_copies(list(new.values()))))
        return [self._flown[key] for key in keys]

    def _fly_copies(self, force_sets: Sequence[Sequence[FittedEffect]]) -> list[float]:
        from sim_bridge.commands import SetpointCommand
        from sim_bridge.swarm_sim import Scenario, SwarmSim

        n, copies = len(self._drones), len(force_sets)
        offset = np.zeros((copies * n, 3))
        offset[:, 0] = np.repeat(np.arange(copies) * self._spacing_m, n)
        names = [f"cf{k + 1}" for k in range(copies * n)]
        config = dataclasses.replace(self._config, drones=tuple(
            dataclasses.replace(d, name=name, start_position_m=tuple(float(c) for c in np.add(d.start_position_m, off)))
            for d, name, off in zip(self._drones * copies, names, offset)))
        config.validate()
        start = np.tile(self._start, (copies, 1)) + offset
        sim = SwarmSim(config)
        try:
            sim.reset(Scenario(start_position_m={nm: tuple(float(c) for c in p) for nm, p in zip(names, start)},
                               hover_start=True), seed=self._seed)
            group = np.repeat(np.arange(copies), n)
            if any(force_sets):
                kf = np.array([d.params.kf_n_per_radps2 for d in config.drones])
                mass = np.array([d.params.mass_kg for d in config.drones])
                sim.add_external_force("gap_effects", copies_hook(
                    force_sets, group, lambda: kf * np.sum(sim.rotor_speed_radps ** 2, axis=1), mass,
                    config.physics_dt_s, vehicle_types=[d.vehicle_type for d in config.drones]))
            flown = np.empty((self._steps, copies * n, 3))
            for k in range(self._steps):
                cmds = {nm: SetpointCommand(p[k] + off, None if v is None else v[k])
                        for nm, (p, v), off in zip(names, self._setpoints * copies, offset)}
                flown[k] = sim.step(cmds).states.position_m
        finally:
            sim.close()
        sq = np.sum((flown - offset - np.tile(self._logged, (1, copies, 1))) ** 2, axis=2)
        inside = np.tile(self._inside, (1, copies))
        rms = []
        for g in range(copies):
            mine = group == g
            d2, ok = sq[:, mine], inside[:, mine]
            rms.append(math.sqrt(float(np.sum(d2[ok])) / max(int(ok.sum()), 1)))
        return rms


def sim_tracking_rms(config, flights_positions: Mapping[str, tuple], references: Mapping[str, Reference],
                     fitted: Sequence[FittedEffect], t_span_s: tuple, seed: int = 0) -> float:
    """RMS distance (m) between simulated and logged positions when the sim tracks the logged references
    with ``fitted`` as external forces (one :class:`TrackingRerun`; measurement effects are skipped)."""
    return TrackingRerun(config, flights_positions, references, t_span_s, seed).fly([fitted])[0]


def _interp_rows(t: np.ndarray, t_log: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(len(t), C) values of the (M, C) series at times ``t`` (linear, held at the ends)."""
    return np.stack([np.interp(t, t_log, values[:, c]) for c in range(values.shape[1])], axis=1)
