"""The lockstep input gate (roles.tick_gate) on hand-written tick sequences with a fake clock.

The truth is the protocol as the mpc_controller's docstring states it: which tick waits for
what, until when, and which tick is released by which input.
"""

from __future__ import annotations

import math

import pytest

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.roles.tick_gate import TickGate, TickWaits

DT_S = 0.01          # 100 Hz control
LINGP_PERIOD_S = 0.1  # 10 Hz LinGP: ticks 0, 10, 20, ... wait for their LinGP
WAITS = TickWaits(lingp_wait_s=0.2, neighbour_wait_s=0.3, startup_wait_s=5.0)


class FakeClock:
    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


def started_gate(clock: FakeClock) -> TickGate:
    """A gate past its first answer: LinGP of tick 0, the neighbour's reference and odometry of tick 0 seen."""
    gate = TickGate(DT_S, LINGP_PERIOD_S, WAITS, ("cf2",), clock)
    gate.note_lingp(0.0, True)
    gate.note_neighbour_reference("cf2", True)
    gate.note_neighbour_odometry("cf2", 0.0, True)
    gate.mark_answered()
    return gate


def test_the_first_tick_waits_for_the_latched_inputs_with_the_startup_bound():
    clock = FakeClock()
    gate = TickGate(DT_S, LINGP_PERIOD_S, WAITS, ("cf2",), clock)
    assert gate.hold(0.0, "x0", uses_lingp=True)
    assert gate.held.deadline_s == pytest.approx(clock.now_s + 5.0)
    assert set(gate.held.missing) == {"first LinGP", "reference of cf2", "LinGP"}
    assert gate.note_lingp(0.0, True) is None            # the reference is still missing
    released = gate.note_neighbour_reference("cf2", True)
    assert released is not None and (released.t_s, released.payload) == (0.0, "x0")
    assert gate.held is None


def test_a_lingp_tick_waits_for_its_own_lingp_and_no_other_tick_does():
    clock = FakeClock()
    gate = started_gate(clock)
    gate.note_neighbour_odometry("cf2", 0.08, True)
    assert not gate.hold(0.09, "x9", True)                # tick 9: no LinGP due, neighbour's tick 8 seen
    gate.note_neighbour_odometry("cf2", 0.09, True)
    assert gate.hold(0.10, "x10", True)                   # tick 10 is a LinGP tick
    assert gate.held.missing == ("LinGP",)
    assert gate.held.deadline_s == pytest.approx(clock.now_s + 0.2)
    assert gate.note_lingp(0.0, True) is None             # an older LinGP does not release it
    released = gate.note_lingp(0.10, True)
    assert released.payload == "x10"


def test_without_the_lingp_controller_nothing_waits_for_a_lingp():
    gate = started_gate(FakeClock())
    gate.note_neighbour_odometry("cf2", 0.09, False)
    assert not gate.hold(0.10, "x10", uses_lingp=False)


def test_a_tick_waits_for_the_neighbours_previous_tick_and_times_out():
    clock = FakeClock()
    gate = started_gate(clock)
    assert gate.hold(0.05, "x5", True)                    # the neighbour's tick 4 has not come
    assert gate.held.missing == ("odometry of cf2",)
    assert gate.note_neighbour_odometry("cf2", 0.03, True) is None  # tick 3 is not tick 4
    clock.now_s += 0.29
    assert gate.expire() is None
    clock.now_s += 0.02                                   # past the 0.3 s bound
    expired = gate.expire()
    assert expired is not None and expired.payload == "x5"
    assert gate.held is None and gate.expire() is None


def test_a_tick_waits_for_every_neighbour_and_is_released_by_the_last_one():
    clock = FakeClock()
    gate = TickGate(DT_S, LINGP_PERIOD_S, WAITS, ("cf2", "cf3"), clock)
    assert gate.hold(0.0, "x0", True)
    assert set(gate.held.missing) == {"first LinGP", "LinGP", "reference of cf2", "reference of cf3"}
    gate.note_lingp(0.0, True)
    assert gate.note_neighbour_reference("cf3", True) is None
    assert gate.note_neighbour_reference("cf2", True).payload == "x0"
    gate.mark_answered()
    assert gate.hold(0.01, "x1", True)                    # tick 1 waits for both neighbours' tick 0
    assert set(gate.held.missing) == {"odometry of cf2", "odometry of cf3"}
    assert gate.note_neighbour_odometry("cf2", 0.0, True) is None
    assert gate.held.t_s == 0.01 and gate.missing(0.01, True) == [("odometry of cf3", 0.3)]
    assert gate.note_neighbour_odometry("cf3", 0.0, True).payload == "x1"


def test_no_neighbour_waits_for_nothing_but_the_lingp():
    gate = TickGate(DT_S, LINGP_PERIOD_S, WAITS, (), FakeClock())
    gate.note_lingp(0.0, True)
    gate.mark_answered()
    assert not gate.hold(0.05, "x5", True)


def test_the_next_tick_hands_the_held_one_back_first_and_may_not_overwrite_it():
    gate = started_gate(FakeClock())
    assert gate.hold(0.05, "x5", True)
    with pytest.raises(ParameterError, match="still held"):
        gate.hold(0.06, "x6", True)
    previous = gate.take_held()
    assert previous.payload == "x5" and gate.take_held() is None


def test_a_zero_bound_turns_its_wait_off():
    gate = TickGate(DT_S, LINGP_PERIOD_S, TickWaits(0.0, 0.0, 0.0), ("cf2",), FakeClock())
    assert not gate.hold(0.0, "x0", True)
    assert gate.missing(0.10, True) == []


@pytest.mark.parametrize("bad", [-0.1, math.nan, math.inf])
def test_bad_bounds_name_the_parameter(bad):
    with pytest.raises(ParameterError, match="neighbour_wait_s"):
        TickWaits(0.2, bad, 5.0)
