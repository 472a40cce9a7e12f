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


def _instant_data(state, thrust_n: np.ndarray, mass_kg: np.ndarray, ground_z_m: float,
                  vehicle_types: Sequence[str]) -> GapData:
    n = len(state.names)
    pos = np.asarray(state.position_m, dtype=float)
    rot = quaternion_to_matrix(np.asarray(state.quaternion_xyzw, dtype=float))
    d = pos[None, :, :] - pos[:, None, :]
    others = np.array([[j for j in range(n) if j != i] for i in range(n)], dtype=int).reshape(n, n - 1)
    neighbour = d[np.arange(n)[:, None], others] if n > 1 else np.zeros((n, 0, 3))
    spec = rot[:, :, 2] * (thrust_n / mass_kg)[:, None]
    return GapData(names=tuple(state.names), drone=np.arange(n), segment=np.arange(n), t_s=np.full(n, state.t_s),
                   position_m=pos, velocity_mps=np.asarray(state.velocity_mps, dtype=float), rotation=rot,
                   thrust_n=thrust_n, mass_kg=mass_kg, specific_accel_mps2=spec, residual_n=np.zeros((n, 3)),
                   neighbour_d_m=neighbour, height_m=pos[:, 2] - ground_z_m, vbat_v=np.full(n, np.nan),
                   dt_s=np.full(n, 0.01), test=np.zeros(n, dtype=bool), sources=("sim",) * n,
                   vehicle_types=tuple(vehicle_types), neighbour_drone=others)


def effect_hook(fitted: FittedEffect, thrust_of: Callable[[], np.ndarray], mass_kg: np.ndarray,
                physics_dt_s: float, ground_z_m: float = 0.0,
                vehicle_types: Optional[Sequence[str]] = None) -> Callable:
    """A SwarmSim external force for one fitted effect.

    Parameters
    ----------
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
    if fitted.name == "motor_lag":
        tau = float(fitted.shape[0])
        gain = float(fitted.gains[0])
        alpha = math.exp(-physics_dt_s / tau)
        state = {"lagged": None}

        def lag_hook(t_s, swarm):
            thrust = np.asarray(thrust_of(), dtype=float)
            if state["lagged"] is None:
                state["lagged"] = thrust.copy()
            out = quaternion_to_matrix(np.asarray(swarm.quaternion_xyzw))[:, :, 2] * \
                (gain * (state["lagged"] - thrust))[:, None]
            state["lagged"] = alpha * state["lagged"] + (1.0 - alpha) * thrust
            return out

        return lag_hook

    def hook(t_s, swarm):
        data = _instant_data(swarm, np.asarray(thrust_of(), dtype=float), mass, ground_z_m, types)
        return fitted.predict(data)

    return hook


def sim_tracking_rms(config, flights_positions: Mapping[str, tuple], references: Mapping[str, Reference],
                     fitted: Sequence[FittedEffect], t_span_s: tuple, seed: int = 0) -> float:
    """RMS distance (m) between simulated and logged positions when the sim tracks the logged references.

    Parameters
    ----------
    config
        A ``sim_bridge`` SimConfig of the nominal simulation (its drones in the order of ``references``).
    flights_positions
        Drone name -> (t_s (M,), position_m (M, 3)) of the logged flight (flight clock).
    references
        Drone name -> :class:`Reference`; the i-th entry flies as the config's i-th drone.
    fitted
        Effects added as external forces (measurement effects are skipped).
    t_span_s
        (start, end) of the re-run on the flight clock.
    """
    from sim_bridge.commands import SetpointCommand
    from sim_bridge.swarm_sim import Scenario, SwarmSim

    names = list(references)
    sim_names = list(config.drone_names)[: len(names)]
    t0, t1 = t_span_s
    start = {sn: tuple(float(c) for c in np.array([np.interp(t0, *_col(flights_positions[n], i)) for i in range(3)]))
             for sn, n in zip(sim_names, names)}
    sim = SwarmSim(config)
    try:
        sim.reset(Scenario(start_position_m=start, hover_start=True), seed=seed)
        kf = np.array([d.params.kf_n_per_radps2 for d in config.drones])
        mass = np.array([d.params.mass_kg for d in config.drones])
        for k, f in enumerate(fitted):
            if f.name in MEASUREMENT_EFFECTS:
                continue
            sim.add_external_force(f"gap_{k}_{f.name}", effect_hook(
                f, lambda: kf * np.sum(sim.rotor_speed_radps ** 2, axis=1), mass, config.physics_dt_s,
                vehicle_types=[d.vehicle_type for d in config.drones]))
        steps = int((t1 - t0) / config.control_dt_s)
        sq, count = 0.0, 0
        for _ in range(steps):
            t = t0 + sim.time_s
            cmds = {}
            for sn, n in zip(sim_names, names):
                p, v = references[n].at(t)
                cmds[sn] = SetpointCommand(p, v)
            res = sim.step(cmds)
            t_now = t0 + res.t_s
            for i, n in enumerate(names):
                tl, pl = flights_positions[n]
                if tl[0] <= t_now <= tl[-1]:
                    logged = np.array([np.interp(t_now, tl, pl[:, c]) for c in range(3)])
                    sq += float(np.sum((res.states.position_m[i] - logged) ** 2))
                    count += 1
        return math.sqrt(sq / max(count, 1))
    finally:
        sim.close()


def _col(track: tuple, i: int) -> tuple[np.ndarray, np.ndarray]:
    t, p = track
    return t, p[:, i]
