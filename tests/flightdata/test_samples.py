"""Typed interaction samples: variable K with padding, neighbour names and types, flight labels.

The truth is a hand-built three-drone flight whose positions are known exactly (all drones on
one time grid, so no interpolation error): which neighbour is within the radius at each time
follows from the positions written below, not from the product.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from lingp_mpc_ros.flightdata import FlightData, FlightDataParams, interaction_samples
from lingp_mpc_ros.flightdata.samples import concatenate_samples
from lingp_mpc_ros.vehicles import UnknownVehicleError

T_S = np.arange(0.0, 2.0, 0.01)
FAR = T_S < 1.0  # first second: "c" is 2 m away from both others


def _hover(name, position_fn, vehicle_type=""):
    n = T_S.size
    mass = 0.03
    return FlightData(name=name, t_s=T_S, position_m=position_fn(T_S), quaternion_xyzw=np.tile([0, 0, 0, 1.0], (n, 1)),
                      velocity_mps=np.zeros((n, 3)), mass_kg=mass, thrust_n=np.full(n, mass * 9.81),
                      source="synthetic", vehicle_type=vehicle_type)


def _flight():
    a = _hover("cf50", lambda t: np.tile([0.0, 0.0, 1.0], (t.size, 1)))             # type from the registry
    b = _hover("cf101", lambda t: np.tile([0.02, 0.0, 1.3], (t.size, 1)))           # type from the registry
    c = _hover("sim1", lambda t: np.where((t < 1.0)[:, None], [2.0, 0.0, 1.0], [0.0, 0.3, 1.0]), "cf2x")
    return [a, b, c]


# |b - a| = 0.30 m, |c - a| = 0.30 m, |c - b| = sqrt(0.02^2 + 0.3^2 + 0.3^2) = 0.4247 m, c far: >= 1.98 m.
EXPECTED_K = {("cf50", True): 1, ("cf50", False): 2, ("cf101", True): 1, ("cf101", False): 2,
              ("sim1", True): 0, ("sim1", False): 2}
TYPES = {"cf50": "cf21_stock", "cf101": "cf21_parrot", "sim1": "cf2x"}


def test_k_per_row_padding_and_types():
    s = interaction_samples(_flight(), FlightDataParams(interaction_radius_m=1.0), flight_label="F1")
    assert s.d_m.shape == (3 * T_S.size, 2, 3)
    far = np.concatenate([FAR] * 3)  # rows of each self are on the same grid
    k = s.mask.sum(axis=1)
    for row in range(len(s)):
        assert k[row] == EXPECTED_K[(s.self_name[row], bool(far[row]))]
    # padding: NaN positions and "" names/types, only after the real slots
    assert np.all(np.isnan(s.d_m[~s.mask])) and np.all(np.isfinite(s.d_m[s.mask]))
    assert set(s.neighbour_name[~s.mask]) == {""} and set(s.neighbour_type[~s.mask]) == {""}
    assert not np.any(~s.mask[:, 0] & s.mask[:, 1])
    assert all(s.self_type[i] == TYPES[s.self_name[i]] for i in range(len(s)))
    for row, slot in zip(*np.nonzero(s.mask)):
        assert s.neighbour_type[row, slot] == TYPES[s.neighbour_name[row, slot]]
        assert s.neighbour_name[row, slot] != s.self_name[row]
    assert set(s.flight) == {"F1"}
    # the d of a known pair, exactly: c seen from a in the second second
    late_a = (s.self_name == "cf50") & ~far
    slot = s.neighbour_name[late_a] == "sim1"
    np.testing.assert_allclose(s.d_m[late_a][slot], np.tile([0.0, 0.3, 0.0], (slot.sum(), 1)), atol=1e-12)
    np.testing.assert_allclose(s.f_a_n, 0.0, atol=1e-12)  # hover thrust = m g, no acceleration


def test_radius_drops_the_far_neighbour():
    s = interaction_samples(_flight(), FlightDataParams(interaction_radius_m=0.35))
    late_b = (s.self_name == "cf101") & np.concatenate([~FAR] * 3)
    assert set(s.neighbour_name[late_b].ravel()) == {"cf50", ""}  # c is 0.4247 m from b


def _row_sets(s):
    return {(s.self_name[i], round(float(s.t_s[i]), 6)):
            frozenset((s.neighbour_name[i, j], tuple(np.round(s.d_m[i, j], 9))) for j in np.flatnonzero(s.mask[i]))
            for i in range(len(s))}


def test_permuting_the_drones_permutes_nothing():
    flights = _flight()
    reference = _row_sets(interaction_samples(flights))
    for order in itertools.permutations(flights):
        assert _row_sets(interaction_samples(list(order))) == reference


def test_unknown_id_names_the_id_and_the_registry():
    flights = _flight()
    flights[0] = _hover("cf7", lambda t: np.tile([0.0, 0.0, 1.0], (t.size, 1)))
    with pytest.raises(UnknownVehicleError, match=r"'cf7'.*vehicles\.yaml"):
        interaction_samples(flights)


def test_concatenate_pads_to_the_largest_k_and_select_keeps_columns():
    three = interaction_samples(_flight(), flight_label="F1")
    two = interaction_samples(_flight()[:2], flight_label="F2")
    assert two.d_m.shape[1] == 1
    both = concatenate_samples([two, three])
    assert both.d_m.shape == (len(two) + len(three), 2, 3)
    assert np.all(np.isnan(both.d_m[: len(two), 1])) and set(both.neighbour_name[: len(two), 1]) == {""}
    assert list(both.flight).count("F2") == len(two)
    sub = both.select(both.flight == "F1")
    np.testing.assert_array_equal(sub.neighbour_type, three.neighbour_type)
