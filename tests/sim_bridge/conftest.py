"""Shared helpers: build a simulator from params/sim.yaml with overrides."""

from __future__ import annotations

import pytest

from sim_bridge.config import all_effects_off, deep_merge, load_sim_config
from sim_bridge.swarm_sim import SwarmSim

GRAVITY_MPS2 = 9.81

#: The physics tests count steps and periods at 240 Hz physics, 120 Hz control and mocap: they
#: pin these rates so that an edit of params/timing.yaml does not change what they check.
TEST_RATES = {"physics_rate_hz": 240.0, "control_rate_hz": 120.0, "mocap": {"rate_hz": 120.0}}


def make_config(overrides=None, effects_off=True, drones=None):
    """Config from params/sim.yaml at :data:`TEST_RATES`; ``drones`` (name -> entry) replaces the file's swarm."""
    overrides = deep_merge(TEST_RATES, overrides)
    if drones is not None:
        overrides["drones"] = drones
    if effects_off:
        overrides = all_effects_off(overrides)
    return load_sim_config(overrides=overrides)


@pytest.fixture
def sim_factory():
    sims = []

    def factory(overrides=None, effects_off=True, drones=None):
        sim = SwarmSim(make_config(overrides, effects_off, drones))
        sims.append(sim)
        return sim

    yield factory
    for sim in sims:
        sim.close()
