"""The lockstep's input gate of one drone's controller: which inputs a tick still waits for, and how long.

In lockstep the bridge publishes tick k and steps when every controller answered it. A
controller that answers tick k before that tick's LinGP, or before every neighbour's odometry
of tick k-1, has arrived flies on older data than in the next run: the runs are no longer
reproducible. DDS may hand the inputs of one tick over in any order, so the controller
holds the tick until its inputs are there, each wait bounded in wall time:

- the first answer waits up to ``startup_wait_s`` for the first LinGP (when the controller
  uses one) and for every neighbour's reference (latched, but possibly still on their way);
- at a LinGP tick (a multiple of the linearizer's period), up to ``lingp_wait_s`` for the
  LinGP stamped with that tick;
- from tick 1 on, up to ``neighbour_wait_s`` for every neighbour's odometry of the previous tick.

A wait ends when the inputs arrived (:meth:`TickGate.note_lingp` and the other ``note_``
methods return the released tick), when its time is up (:meth:`TickGate.expire`), or when the
next odometry comes first (:meth:`TickGate.take_held`, so every tick is answered, in order). ROS-free: the ``mpc_controller`` node feeds it and answers the ticks.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any, Callable, Optional, Sequence

from lingp_mpc_ros.errors import ParameterError

#: Stamps within this many seconds are the same tick (sums of sim-time steps round).
STAMP_TOLERANCE_S = 1e-9


@dataclasses.dataclass(frozen=True)
class TickWaits:
    """Wall-time bounds of the waits (s); 0 turns that wait off.

    Attributes
    ----------
    lingp_wait_s
        At a LinGP tick, for that tick's LinGP.
    neighbour_wait_s
        For the neighbours' odometry of the previous tick.
    startup_wait_s
        Before the first answer, for the first LinGP and the neighbours' references.
    """

    lingp_wait_s: float
    neighbour_wait_s: float
    startup_wait_s: float

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ParameterError(f"mpc_controller: parameter {field.name}={value!r}: expected a finite number >= 0 s")


@dataclasses.dataclass(frozen=True)
class HeldTick:
    """A tick waiting for its inputs: its stamp (s, sim time), the payload to answer it with
    (e.g. the state), the wall-clock deadline (``clock()`` s) and what it waits for."""

    t_s: float
    payload: Any
    deadline_s: float
    missing: tuple[str, ...]


class TickGate:
    """The wait state of one drone's controller (see the module docstring).

    Parameters
    ----------
    dt_s
        Control period (s): the previous tick of ``t_s`` is ``t_s - dt_s``.
    lingp_period_s
        Period of the linearizer (s); ticks at its multiples wait for their LinGP.
    waits
        The wall-time bounds.
    neighbours
        Names of the neighbours whose odometry and references are awaited (empty: none).
    clock
        Wall clock (s), ``time.monotonic`` by default; tests pass a fake one.
    """

    def __init__(self, dt_s: float, lingp_period_s: float, waits: TickWaits, neighbours: Sequence[str],
                 clock: Callable[[], float] = time.monotonic) -> None:
        for name, value in (("dt_s", dt_s), ("lingp_period_s", lingp_period_s)):
            if not (math.isfinite(value) and value > 0.0):
                raise ParameterError(f"TickGate: {name}={value!r}: expected a finite period > 0 s")
        self.dt_s = dt_s
        self.lingp_period_s = lingp_period_s
        self.waits = waits
        if isinstance(neighbours, str) or len(set(neighbours)) != len(neighbours):
            raise ParameterError(f"TickGate: neighbours={neighbours!r}: expected a sequence of distinct drone names")
        self.neighbours = tuple(neighbours)
        self._clock = clock
        self.latest_lingp_t_s = -math.inf
        self.latest_neighbour_t_s = {n: -math.inf for n in self.neighbours}
        self.neighbour_references_seen: set[str] = set()
        self.answered = False
        self.held: Optional[HeldTick] = None

    # ----------------------------------------------------------------- inputs
    def note_lingp(self, t_s: float, uses_lingp: bool) -> Optional[HeldTick]:
        """A LinGP stamped ``t_s`` arrived; the held tick if that completed its inputs."""
        self.latest_lingp_t_s = max(self.latest_lingp_t_s, t_s)
        return self._release_if_complete(uses_lingp)

    def note_neighbour_odometry(self, neighbour: str, t_s: float, uses_lingp: bool) -> Optional[HeldTick]:
        """The odometry of ``neighbour`` stamped ``t_s`` arrived; the held tick if now complete."""
        self.latest_neighbour_t_s[neighbour] = max(self.latest_neighbour_t_s[neighbour], t_s)
        return self._release_if_complete(uses_lingp)

    def note_neighbour_reference(self, neighbour: str, uses_lingp: bool) -> Optional[HeldTick]:
        """The reference of ``neighbour`` arrived; the held tick if now complete."""
        self.neighbour_references_seen.add(neighbour)
        return self._release_if_complete(uses_lingp)

    # ------------------------------------------------------------------ ticks
    def missing(self, t_s: float, uses_lingp: bool) -> list[tuple[str, float]]:
        """The inputs of the tick at ``t_s`` (s) that have not arrived, with their wait bounds (s)."""
        w = self.waits
        out = []
        if not self.answered:
            if uses_lingp and self.latest_lingp_t_s == -math.inf:
                out.append(("first LinGP", w.startup_wait_s))
            out += [(f"reference of {n}", w.startup_wait_s) for n in self.neighbours
                    if n not in self.neighbour_references_seen]
        phase = t_s / self.lingp_period_s
        on_lingp_tick = abs(phase - round(phase)) < 1e-6
        if uses_lingp and on_lingp_tick and self.latest_lingp_t_s < t_s - STAMP_TOLERANCE_S:
            out.append(("LinGP", w.lingp_wait_s))
        previous_s = t_s - self.dt_s
        if previous_s >= -STAMP_TOLERANCE_S:
            out += [(f"odometry of {n}", w.neighbour_wait_s) for n, t in self.latest_neighbour_t_s.items()
                    if t < previous_s - STAMP_TOLERANCE_S]
        return [(what, wait_s) for what, wait_s in out if wait_s > 0.0]

    def hold(self, t_s: float, payload: Any, uses_lingp: bool) -> bool:
        """Hold the new tick at ``t_s`` if an input is missing; whether it was held.

        Take a tick still held first (:meth:`take_held`): the next odometry came first, and
        every tick gets its answer, in order.
        """
        if self.held is not None:
            raise ParameterError(f"TickGate.hold: tick t={self.held.t_s} s is still held; take_held() it first")
        missing = self.missing(t_s, uses_lingp)
        if missing:
            self.held = HeldTick(t_s, payload, self._clock() + max(w for _, w in missing),
                                 tuple(what for what, _ in missing))
        return bool(missing)

    def take_held(self) -> Optional[HeldTick]:
        """The held tick (to be answered with what has arrived), no longer held; None if none."""
        held, self.held = self.held, None
        return held

    def expire(self) -> Optional[HeldTick]:
        """The held tick if its wait is over (to be answered with what has arrived)."""
        if self.held is not None and self._clock() >= self.held.deadline_s:
            held, self.held = self.held, None
            return held
        return None

    def mark_answered(self) -> None:
        """A tick was answered (the startup waits are over)."""
        self.answered = True

    def _release_if_complete(self, uses_lingp: bool) -> Optional[HeldTick]:
        if self.held is not None and not self.missing(self.held.t_s, uses_lingp):
            held, self.held = self.held, None
            return held
        return None
