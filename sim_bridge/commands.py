"""Per-drone commands and their sanitation (bad input is counted per drone with a reason).

A drone is flown either by squared rotor speeds (:class:`MotorCommand`), by a setpoint
(:class:`SetpointCommand`) that the onboard PID tracks, or by a full-state setpoint
(:class:`FullStateCommand`, Crazyswarm2's ``cmd_full_state``) that the onboard tracking
controller (:mod:`sim_bridge.onboard_tracking`) tracks. A plain array of 4 values is
accepted as a motor command.

Motor-command rules (reasons as counted):

``non_finite``  any NaN/inf entry: the whole command is rejected (the previous command stays
                and the command timeout keeps running);
``bad_shape``   not 4 values: rejected;
``negative``    entries < 0: clamped to the minimum rotor speed squared;
``over_limit``  entries > w_max^2: clamped to w_max^2.
Setpoints and full-state setpoints with NaN/inf or wrong shapes are rejected as ``non_finite_setpoint`` / ``bad_shape``.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Mapping, Optional, Union

import numpy as np


@dataclass(frozen=True)
class MotorCommand:
    """Squared rotor speeds [w0^2 .. w3^2] in (rad/s)^2, rotor order of docs/CONVENTIONS.md."""

    rotor_speed_sq_radps2: np.ndarray


@dataclass(frozen=True)
class SetpointCommand:
    """Setpoint for the onboard PID: position (m, world), optional velocity feed-forward (m/s), yaw (rad)."""

    position_m: np.ndarray
    velocity_mps: Optional[np.ndarray] = None
    yaw_rad: float = 0.0


@dataclass(frozen=True)
class FullStateCommand:
    """A full-state setpoint (world frame): what Crazyswarm2's ``FullState`` carries, in SI.

    Attributes
    ----------
    position_m, velocity_mps, acceleration_mps2
        (3,) each, world frame; the acceleration excludes gravity (0 at hover).
    yaw_rad
        Heading setpoint (rad).
    angular_velocity_body_radps
        (3,) body-rate setpoint (rad/s, body frame).
    """

    position_m: np.ndarray
    velocity_mps: np.ndarray
    acceleration_mps2: np.ndarray
    yaw_rad: float = 0.0
    angular_velocity_body_radps: np.ndarray = field(default_factory=lambda: np.zeros(3))


Command = Union[MotorCommand, SetpointCommand, FullStateCommand, np.ndarray, list, tuple]


@dataclass(frozen=True)
class CommandEvent:
    """One bad command seen in a step: which drone, why, and the offending value."""

    drone: str
    reason: str
    value: tuple


class CommandSanitizer:
    """Clamp or reject commands for N drones and count the reasons per drone.

    Parameters
    ----------
    names
        Drone names.
    u_min, u_max
        Per-drone bounds on squared rotor speed ((rad/s)^2), shape (N,).
    """

    def __init__(self, names: tuple[str, ...], u_min: np.ndarray, u_max: np.ndarray) -> None:
        self.names = names
        self.u_min = np.asarray(u_min, dtype=float)
        self.u_max = np.asarray(u_max, dtype=float)
        self._u_min_col, self._u_max_col = self.u_min[:, None], self.u_max[:, None]
        self.counts: dict[str, Counter] = {}
        self.events: list[CommandEvent] = []
        self.reset()

    def _flag(self, i: int, reason: str, value: np.ndarray) -> None:
        self.counts[self.names[i]][reason] += 1
        self._total += 1
        self.events.append(CommandEvent(self.names[i], reason, tuple(np.ravel(value).tolist())))

    def motor(self, i: int, raw) -> Optional[np.ndarray]:
        """Sanitized (4,) squared rotor speeds for drone row ``i``, or None if rejected."""
        try:
            u = np.asarray(raw, dtype=float).ravel()
        except (TypeError, ValueError):
            self._flag(i, "bad_shape", np.array([], dtype=float))
            return None
        if u.shape != (4,):
            self._flag(i, "bad_shape", u)
            return None
        lo, hi = self.u_min[i], self.u_max[i]
        # Fast path for the usual good command (NaN fails both comparisons).
        if lo <= np.minimum.reduce(u) and np.maximum.reduce(u) <= hi:
            return u
        if not np.all(np.isfinite(u)):
            self._flag(i, "non_finite", u)
            return None
        if np.any(u < 0.0):
            self._flag(i, "negative", u)
        if np.any(u > hi):
            self._flag(i, "over_limit", u)
        return np.clip(u, lo, hi)

    def motors_all_good(self, commands: Mapping[str, object]) -> Optional[np.ndarray]:
        """(N, 4) squared rotor speeds if ``commands`` has a motor command for every drone, in
        swarm order, each of shape (4,) and within the limits (what :meth:`motor` returns
        unchanged, with no event); None otherwise, and the caller sanitizes one by one.

        The streaming MPC case, checked with a few numpy calls for the swarm instead of a
        few per drone.
        """
        if tuple(commands) != self.names:
            return None
        raws = []
        for cmd in commands.values():
            if isinstance(cmd, SetpointCommand):
                return None
            raws.append(cmd.rotor_speed_sq_radps2 if isinstance(cmd, MotorCommand) else cmd)
        try:
            u = np.array(raws, dtype=float)
        except (TypeError, ValueError):
            return None
        if u.shape != (len(self.names), 4):
            return None
        # NaN fails both comparisons. One ufunc reduction (ndarray.all goes through a Python wrapper).
        if np.logical_and.reduce(((u >= self._u_min_col) & (u <= self._u_max_col)), axis=None):
            return u
        return None

    def setpoint(self, i: int, sp: SetpointCommand) -> Optional[SetpointCommand]:
        """Validated setpoint (arrays as float), or None if rejected."""
        try:
            pos = np.asarray(sp.position_m, dtype=float).ravel()
            vel = np.zeros(3) if sp.velocity_mps is None else np.asarray(sp.velocity_mps, dtype=float).ravel()
            yaw = float(sp.yaw_rad)
        except (TypeError, ValueError):
            self._flag(i, "bad_shape", np.array([], dtype=float))
            return None
        if pos.shape != (3,) or vel.shape != (3,):
            self._flag(i, "bad_shape", np.concatenate([pos, vel]))
            return None
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel)) and np.isfinite(yaw)):
            self._flag(i, "non_finite_setpoint", np.concatenate([pos, vel, [yaw]]))
            return None
        return SetpointCommand(pos, vel, yaw)

    def full_state(self, i: int, sp: FullStateCommand) -> Optional[FullStateCommand]:
        """Validated full-state setpoint (arrays as float), or None if rejected."""
        try:
            vectors = [np.asarray(v, dtype=float).ravel() for v in
                       (sp.position_m, sp.velocity_mps, sp.acceleration_mps2, sp.angular_velocity_body_radps)]
            yaw = float(sp.yaw_rad)
        except (TypeError, ValueError):
            self._flag(i, "bad_shape", np.array([], dtype=float))
            return None
        flat = np.concatenate(vectors + [[yaw]])
        if any(v.shape != (3,) for v in vectors):
            self._flag(i, "bad_shape", flat)
            return None
        if not np.all(np.isfinite(flat)):
            self._flag(i, "non_finite_setpoint", flat)
            return None
        return FullStateCommand(vectors[0], vectors[1], vectors[2], yaw, vectors[3])

    def take_events(self) -> tuple[CommandEvent, ...]:
        """Events since the last call (the node turns them into throttled warnings)."""
        events, self.events = tuple(self.events), []
        return events

    def snapshot(self) -> dict[str, dict[str, int]]:
        """Cumulative counts per drone and reason since reset (a new dict when they changed)."""
        if self._snapshot is None or self._total != self._snapshot_total:
            self._snapshot = {n: dict(c) for n, c in self.counts.items()}
            self._snapshot_total = self._total
        return self._snapshot

    def reset(self) -> None:
        """Forget all counts and events."""
        self.counts = {n: Counter() for n in self.names}
        self.events = []
        self._snapshot = None
        self._snapshot_total = 0
        self._total = 0
