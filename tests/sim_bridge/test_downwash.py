"""Downwash presets against their formulas, pair summation and heterogeneous scaling."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from sim_bridge.config import DownwashParams, PaperDownwashParams, load_sim_config
from sim_bridge.downwash import DownwashModel, realistic_force_z_n
from sim_bridge.swarm_sim import Scenario
from tests.conftest import REPO_ROOT, sim_yaml, vehicles_yaml

R_PROP = 0.0231
GRAM_N = 9.80665e-3


def realistic_constants() -> dict:
    """The ``realistic`` preset's constants as params/sim.yaml states them (the reference mass: its
    ``reference_vehicle``'s mass as params/vehicles.yaml states it)."""
    c = dict(sim_yaml()["effects"]["downwash"]["realistic"])
    c["reference_mass_kg"] = vehicles_yaml()["types"][c.pop("reference_vehicle")]["mass_kg"]
    return c


def yaml_gain(receiver_type, source_type, source_mass_kg, c):
    """s_ij as params/sim.yaml states it: the pair_gains entry of the two types, else m_j / m_ref."""
    block = c.get("pair_gains") or {}
    for r, s, g in zip(block.get("receivers", []), block.get("sources", []), block.get("gains", [])):
        if (r, s) == (receiver_type, source_type):
            return g
    return source_mass_kg / c["reference_mass_kg"]


def realistic_formula(dz, dxy, upper_mass_kg, c, gain=None):
    """The documented preset, written out: -A s (1 - e^(-dz/rise)) e^(-dz/decay) e^(-dxy^2 / 2 w^2),
    w = w0 + s dz, for dz > 0 (the neighbour above), 0 otherwise; s = ``gain``, or m_j / m_ref."""
    if dz <= 0:
        return 0.0
    s = upper_mass_kg / c["reference_mass_kg"] if gain is None else gain
    w = c["width_0_m"] + c["width_slope"] * dz
    return (-c["amplitude_n"] * s * (1.0 - math.exp(-dz / c["rise_m"]))
            * math.exp(-dz / c["decay_m"]) * math.exp(-0.5 * (dxy / w) ** 2))


def gym_formula(dz, dxy, r=R_PROP):
    """gym-pybullet-drones' downwash, written out from its definition."""
    alpha = 2267.18 * (r / (4 * dz)) ** 2
    beta = 0.16 * dz - 0.11
    return -alpha * math.exp(-0.5 * (dxy / beta) ** 2)


@pytest.mark.parametrize("dz", [0.3, 0.5, 0.8, 1.0, 1.5])
@pytest.mark.parametrize("dxy", [0.0, 0.01, 0.03, 0.1])
def test_paper_preset_equals_formula(dz, dxy):
    # At these points |beta| >= beta_min (1 cm) and dz >= dz_min: the preset is the literal formula,
    # including beta < 0 (dz < 0.6875 m) where only beta^2 enters.
    model = DownwashModel(DownwashParams(preset="paper"), np.full(2, R_PROP), np.full(2, 0.027))
    pos = np.array([[0.0, 0.0, 0.0], [dxy, 0.0, dz]])
    f = model.forces_z_n(pos)
    assert f[0] == pytest.approx(gym_formula(dz, dxy), rel=1e-12, abs=1e-300)
    assert f[1] == 0.0  # the upper drone feels nothing


def test_paper_preset_singularity_is_finite():
    params = PaperDownwashParams()
    model = DownwashModel(DownwashParams(preset="paper"), np.full(2, R_PROP), np.full(2, 0.027))
    dz0 = -params.coeff_3_m / params.coeff_2_per_m  # beta = 0 at 0.6875 m
    alpha = params.coeff_1 * (R_PROP / (4 * dz0)) ** 2
    below = model.forces_z_n(np.array([[0, 0, 0], [0, 0, dz0]]))[0]
    side = model.forces_z_n(np.array([[0, 0, 0], [0.01, 0, dz0]]))[0]
    assert below == pytest.approx(-alpha, rel=1e-12)
    # Width floored at beta_min = 1 cm: exp(-0.5) at 1 cm lateral.
    assert side == pytest.approx(-alpha * math.exp(-0.5), rel=1e-12)
    # dz < dz_min uses alpha(dz_min): finite and bounded.
    tiny = model.forces_z_n(np.array([[0, 0, 0], [0, 0, 1e-6]]))[0]
    assert np.isfinite(tiny)


@pytest.mark.parametrize("dz", [-0.2, 0.0, 0.005, 0.05, 0.3, 0.55, 1.2])
@pytest.mark.parametrize("dxy", [0.0, 0.02, 0.06, 0.2])
def test_realistic_preset_equals_formula(dz, dxy):
    """Every way the simulator and the calibration tool evaluate the preset gives the written-out formula."""
    c = realistic_constants()
    config = load_sim_config()
    masses = np.array([0.032, 0.067])  # the upper drone is heavier than the calibration's: s_ij = 67/32
    model = DownwashModel(config.effects.downwash, np.full(2, R_PROP), masses)
    pos = np.array([[0.1, -0.2, 1.0], [0.1 + dxy * 0.6, -0.2 + dxy * 0.8, 1.0 + dz]])
    want = realistic_formula(dz, dxy, masses[1], c)
    # Same expression evaluated in another order: rounding only (1e-12 relative).
    assert model.forces_z_n(pos)[0] == pytest.approx(want, rel=1e-12, abs=1e-300)
    assert model.pair_forces_z_n(pos)[0, 1] == pytest.approx(want, rel=1e-12, abs=1e-300)
    assert realistic_force_z_n(dz, dxy, masses[1] / c["reference_mass_kg"], config.effects.downwash.realistic) == \
        pytest.approx(want, rel=1e-12, abs=1e-300)
    if dz > 0:
        assert model.forces_z_n(pos)[1] == 0.0  # the upper drone feels nothing


def test_calibration_tool_recovers_the_formula_it_fits():
    """tools/calibrate_downwash.py on synthetic rows drawn from the written-out formula (plus the
    thrust-model offset of -0.5 g and 1 mN noise) returns the generating constants.

    Tolerance 5 % on the amplitude, decay and width: the tool fits bin medians, which sit where
    the bins' force medians do not quite (measured: at most 3.5 % over seeds 0-5). The rise length
    (1.4 cm) lies inside the first 5 cm bin, so only its order is identified (measured +28..+61 %):
    factor 2.
    """
    spec = importlib.util.spec_from_file_location("calibrate_downwash", REPO_ROOT / "tools" / "calibrate_downwash.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    c = realistic_constants()
    rng = np.random.default_rng(0)
    n = 40000
    dz = rng.uniform(-0.3, 0.8, n)
    dxy = 0.3 * np.sqrt(rng.uniform(0.0, 1.0, n))
    ang = rng.uniform(0.0, 2 * math.pi, n)
    d = np.stack([dxy * np.cos(ang), dxy * np.sin(ang), dz], axis=1)
    offset_n = -0.5 * GRAM_N
    f = np.array([realistic_formula(a, b, c["reference_mass_kg"], c) for a, b in zip(dz, dxy)])
    f += offset_n + rng.normal(0.0, 1e-3, n)
    fitted, offset = tool.fit(d, f, reference_mass_kg=c["reference_mass_kg"])
    for name in ("amplitude_n", "decay_m", "width_0_m", "width_slope"):
        assert getattr(fitted, name) == pytest.approx(c[name], rel=0.05), name
    assert 0.5 * c["rise_m"] < fitted.rise_m < 2.0 * c["rise_m"]
    assert offset == pytest.approx(offset_n, abs=0.05 * GRAM_N)


def test_downwash_sums_over_all_drones_above_and_is_permutation_invariant():
    model = DownwashModel(DownwashParams(preset="realistic"), np.full(3, R_PROP), np.full(3, 0.032))
    pos = np.array([[0.0, 0.0, 0.0], [0.02, 0.0, 0.3], [0.0, -0.03, 0.5]])
    total = model.forces_z_n(pos)[0]
    pair = DownwashModel(DownwashParams(preset="realistic"), np.full(2, R_PROP), np.full(2, 0.032))
    pair_1 = pair.forces_z_n(pos[[0, 1]])[0]
    pair_2 = pair.forces_z_n(pos[[0, 2]])[0]
    assert total == pytest.approx(pair_1 + pair_2, rel=1e-12)
    perm = [2, 0, 1]
    np.testing.assert_allclose(model.forces_z_n(pos[perm]), model.forces_z_n(pos)[perm], rtol=1e-12)


def test_heavier_upper_drone_pushes_harder():
    # 67 g drone above a 32 g one, no vehicle types known (no calibrated pair): the realistic preset
    # scales with the upper drone's mass.
    masses = np.array([0.032, 0.067])
    model = DownwashModel(DownwashParams(preset="realistic"), np.full(2, R_PROP), masses)
    ref = DownwashModel(DownwashParams(preset="realistic"), np.full(2, R_PROP), np.full(2, 0.032))
    pos = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.4]])
    assert model.forces_z_n(pos)[0] == pytest.approx(ref.forces_z_n(pos)[0] * 0.067 / 0.032, rel=1e-12)


def test_sim_reports_true_interaction_force(sim_factory):
    drones = {"cf1": {"model": "cf21_stock", "start_position_m": [0.0, 0.0, 1.0]},
              "cf2": {"model": "cf21_parrot", "start_position_m": [0.03, 0.0, 1.4]}}
    sim = sim_factory({"effects": {"downwash": {"enabled": True, "preset": "realistic"}}}, drones=drones)
    sim.reset(Scenario(hover_start=True), seed=0)
    cmds = {d.name: np.full(4, d.params.hover_rotor_speed_radps ** 2) for d in sim.config.drones}
    result = sim.step(cmds)
    # Truth: the written-out formula at the start positions, with the file's gain of a stock drone
    # under a Parrot frame.
    c = realistic_constants()
    masses = [d.params.mass_kg for d in sim.config.drones]
    gain = yaml_gain("cf21_stock", "cf21_parrot", masses[1], c)
    assert gain != pytest.approx(masses[1] / c["reference_mass_kg"], rel=0.05)  # the pair is calibrated
    expected = np.array([realistic_formula(0.4, 0.03, masses[1], c, gain), 0.0])
    # Positions move by < 1e-4 m during the period; the force is averaged over it.
    np.testing.assert_allclose(result.interaction_force_n[:, 2], expected, rtol=1e-3)
    np.testing.assert_allclose(result.interaction_force_n[:, :2], 0.0)
    assert result.interaction_force_n[0, 2] < -0.05  # about -8 g * 1.4
    # Newton: the lower drone's vertical acceleration is the downwash over its mass.
    m = sim.config.drones[0].params.mass_kg
    assert result.states.velocity_mps[0, 2] == pytest.approx(expected[0] / m * result.t_s, rel=2e-3)


def test_pair_gains_apply_to_their_vehicle_types_and_the_mass_ratio_to_the_rest():
    # A stack cf2x (bottom), cf21_stock, cf21_parrot, cf21_stock (top), slightly offset laterally:
    # every ordered pair against the written-out formula with the file's gain (or m_j / m_ref).
    config = load_sim_config()
    c = realistic_constants()
    types = ["cf2x", "cf21_stock", "cf21_parrot", "cf21_stock"]
    masses = np.array([vehicles_yaml()["types"][t].get("mass_kg", 0.032) for t in types])
    model = DownwashModel(config.effects.downwash, np.full(4, R_PROP), masses, types)
    pos = np.array([[0.0, 0.0, 0.0], [0.02, 0.0, 0.25], [0.0, 0.03, 0.5], [-0.01, 0.0, 0.8]])
    pair = model.pair_forces_z_n(pos)
    for i in range(4):
        for j in range(4):
            d = pos[j] - pos[i]
            want = 0.0 if i == j else realistic_formula(d[2], math.hypot(d[0], d[1]), masses[j], c,
                                                        yaml_gain(types[i], types[j], masses[j], c))
            assert pair[i, j] == pytest.approx(want, rel=1e-12, abs=1e-15), (types[i], types[j])


@pytest.mark.parametrize("block, match", [
    ({"receivers": ["cf21_stock"], "sources": [], "gains": [1.0]}, "lengths"),
    ({"receivers": ["cf21_tiny"], "sources": ["cf21_stock"], "gains": [1.0]}, "receivers has 'cf21_tiny'"),
    ({"receivers": ["cf21_stock"], "sources": ["cf21_stock"], "gains": [-1.0]}, "gain -1.0"),
    ({"receivers": ["cf2x", "cf2x"], "sources": ["cf2x", "cf2x"], "gains": [1.0, 2.0]}, "listed twice"),
])
def test_bad_pair_gain_blocks_are_rejected_by_name(block, match):
    from sim_bridge.errors import SimConfigError

    with pytest.raises(SimConfigError, match=f"pair_gains.*{match}"):
        load_sim_config(overrides={"effects": {"downwash": {"realistic": {"pair_gains": block}}}})
