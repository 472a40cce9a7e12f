"""Data whose effect is withheld: hidden-effect simulator flights and the scoring of the diagnosis.

Each case switches on a hidden effect in the simulator (its own implementation, whose form
the library does not share) with a seeded random magnitude, flies two drones on the onboard
PID along a random walk that passes one drone over the other and near the ground, and logs
what a real log holds: mocap pose (with its noise and latency), velocity and acceleration
differentiated from it, the commanded thrust, the reference. The diagnosis sees only that.

Kinds: ``none`` (no effect), ``single`` (one library effect), ``two`` (two effects),
``outside`` (a force no candidate models: a lateral gust field fixed in the room),
``shape`` (a downwash outside the library's jet family: see :func:`other_shape_downwash_z_n`),
``swap`` (two drones swapping places, the lower one passing under the upper one, with motor
lag and downwash both on: the jet must come first by consequence) and ``hover`` (both drones
hold their spot the whole flight, apart, in a steady wind).

Magnitudes of the simulator's own effects are relative to its calibrated values in params/sim.yaml.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import tempfile
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
from scipy.signal import savgol_filter

from lingp_mpc_ros.flightdata import FlightData
from lingp_mpc_ros.gap.config import GapParams
from lingp_mpc_ros.gap.diagnose import EXPLAINED, NO_GAP, PARTLY, UNEXPLAINED, GapDiagnosis, diagnose
from lingp_mpc_ros.gap.simrun import Reference
from lingp_mpc_ros.sweep import Cell, SweepOptions, run_sweep

SINGLE_EFFECTS = ("downwash", "ground_effect", "rotor_drag", "motor_lag", "thrust_scale", "mass_offset",
                  "bias_wind", "mocap_latency")
# Pairs the force channel cannot tell apart: a thrust factor and a mass offset give the same force;
# a pose latency tau and a motor lag tau both give -tau R e_z dT/dt to first order (they differ only
# in how they treat fast thrust changes), so the benchmark scores each pair as one class.
ALIASES = {"thrust_scale": {"thrust_scale", "mass_offset"}, "mass_offset": {"thrust_scale", "mass_offset"},
           "motor_lag": {"motor_lag", "mocap_latency"}, "mocap_latency": {"motor_lag", "mocap_latency"}}
GRAM_N = 9.80665e-3


@dataclasses.dataclass(frozen=True)
class BenchmarkCase:
    """One generated flight: what was hidden and how strong (parameters in the simulator's own terms)."""

    index: int
    kind: str
    effects: tuple
    magnitudes: dict
    seed: int


@dataclasses.dataclass(frozen=True)
class GeneratedFlight:
    """Logs of a generated flight (as a real log would hold them) and the references flown."""

    case: BenchmarkCase
    flights: tuple
    references: dict


def base_overrides() -> dict:
    """Nominal simulation for the benchmark: every effect off, realistic sensing, the rates of params/timing.yaml."""
    from sim_bridge.config import all_effects_off

    return all_effects_off({
        "mocap": {"latency_s": 0.0, "position_std_m": 0.0002, "angle_std_rad": 0.001},
        "onboard_estimate": {"velocity_std_mps": 0.04, "rate_std_radps": 0.02},
        "drones": {"cf1": {"model": "cf2x", "motor_tau_s": 0.0, "start_position_m": [0.0, 0.0, 0.4]},
                   "cf2": {"model": "cf2x", "motor_tau_s": 0.0, "start_position_m": [0.4, 0.0, 0.6]}},
    })


def nominal_config():
    from sim_bridge.config import load_sim_config

    return load_sim_config(overrides=base_overrides())


def draw_cases(n_cases: int, seed: int, n_swap: int = 0, n_hover: int = 0) -> list[BenchmarkCase]:
    """A seeded list of cases: ~10 % none, ~10 % two, one outside, one shape, the rest single effects;
    then ``n_swap`` swap and ``n_hover`` hover cases (from a stream of their own, so the first
    ``n_cases`` are the same whatever the numbers of the others)."""
    rng = np.random.default_rng(seed)
    kinds = []
    n_none = max(1, round(0.1 * n_cases))
    n_two = max(1, round(0.1 * n_cases)) if n_cases >= 8 else 0
    n_special = 2 if n_cases >= 6 else 0
    n_single = max(n_cases - n_none - n_two - n_special, 0)
    kinds += ["single"] * n_single + ["none"] * n_none + ["two"] * n_two + ["outside", "shape"][:n_special]
    kinds = kinds[:n_cases]
    cases = []
    singles = list(SINGLE_EFFECTS)
    for i, kind in enumerate(kinds):
        if kind == "single":
            effects = (singles[i % len(singles)],)
        elif kind == "two":
            pair = rng.choice([0, 1, 2], size=2, replace=False)
            effects = tuple(("downwash", "thrust_scale", "rotor_drag")[k] for k in sorted(pair))
        elif kind == "outside":
            effects = ("gust_field",)
        elif kind == "shape":
            effects = ("downwash",)
        else:
            effects = ()
        mags = {e: float(rng.uniform(0.0, 1.0)) for e in effects}
        cases.append(BenchmarkCase(i, kind, effects, mags, int(rng.integers(0, 2 ** 31 - 1))))
    extra = np.random.default_rng([seed, 1])
    for kind, effects in [("swap", ("downwash", "motor_lag"))] * n_swap + [("hover", ("bias_wind",))] * n_hover:
        mags = {e: float(extra.uniform(0.0, 1.0)) for e in effects}
        cases.append(BenchmarkCase(len(cases), kind, effects, mags, int(extra.integers(0, 2 ** 31 - 1))))
    return cases


def other_shape_downwash_z_n(d_m: np.ndarray, amplitude_n: float, width_m: float = 0.05,
                             reach_m: float = 0.8) -> np.ndarray:
    """A downwash outside the library's family: f_z (N) on a drone from each neighbour at ``d_m`` (..., 3).

    f_z = -A (1 + (d_xy / w)^2)^-2 max(0, 1 - d_z / reach) for d_z > 0: polynomial tails across
    (the library: Gaussian), a constant width and a linear fade with height (the library: a
    width growing with d_z and an exponential decay), no rise near d_z = 0.
    """
    d = np.asarray(d_m, dtype=float)
    dz = d[..., 2]
    across = (1.0 + (d[..., 0] ** 2 + d[..., 1] ** 2) / width_m ** 2) ** -2
    return np.where(dz > 0.0, -amplitude_n * across * np.clip(1.0 - dz / reach_m, 0.0, None), 0.0)


def _other_shape_hook(amplitude_n: float):
    def hook(t, s):
        p = np.asarray(s.position_m, dtype=float)
        out = np.zeros((len(s.names), 3))
        out[:, 2] = other_shape_downwash_z_n(p[None, :, :] - p[:, None, :], amplitude_n).sum(axis=1)
        return out

    return hook


def _hidden_overrides(case: BenchmarkCase) -> tuple[dict, list]:
    """Simulator overrides and extra external forces realising the case's hidden effects."""
    from sim_bridge.config import load_sim_config

    calibrated = load_sim_config().effects
    ov: dict = {"effects": {}, "mocap": {}, "drones": {}}
    hooks = []
    sign = 1.0 if case.seed % 2 else -1.0
    for e in case.effects:
        u = case.magnitudes[e]
        if e == "downwash" and case.kind == "shape":
            # About the calibrated preset of a 27 g drone directly below at d_z = 0.3 m (0.09 N), same spread.
            amp = 0.155 * (0.7 + 0.8 * u)
            hooks.append(("other_shape_downwash", _other_shape_hook(amp)))
        elif e == "downwash":
            real = {"amplitude_n": calibrated.downwash.realistic.amplitude_n * (0.7 + 0.8 * u)}
            ov["effects"]["downwash"] = {"enabled": True, "preset": "realistic", "realistic": real}
        elif e == "ground_effect":
            ov["effects"]["ground_effect"] = {"enabled": True, "coeff": 6.0 + 9.0 * u}
        elif e == "rotor_drag":
            k = 1.5 + 2.0 * u
            drag = calibrated.rotor_drag
            ov["effects"]["rotor_drag"] = {"enabled": True, "coeff_xy": drag.coeff_xy * k, "coeff_z": drag.coeff_z * k}
        elif e == "motor_lag" and case.kind == "swap":
            # slow motors: the lag's fast, zero-mean force then rivals the jet's share of the variance
            ov["drones"]["motor_tau_s"] = 0.05 + 0.05 * u
        elif e == "motor_lag":
            ov["drones"]["motor_tau_s"] = 0.03 + 0.05 * u
        elif e == "thrust_scale":
            ov["effects"]["thrust_scale"] = {"enabled": True, "scale": 1.0 + sign * (0.06 + 0.06 * u)}
        elif e == "mass_offset":
            ov["effects"]["mass_offset"] = {"enabled": True, "offset_kg": sign * (0.0015 + 0.002 * u)}
        elif e == "mocap_latency":
            ov["mocap"]["latency_s"] = 0.02 + 0.03 * u
        elif e == "bias_wind":
            ang = 2 * math.pi * u
            f = (1.5 + 1.5 * u) * GRAM_N
            vec = np.array([f * math.cos(ang), f * math.sin(ang), 0.0])
            hooks.append(("bias", lambda t, s, vec=vec: np.tile(vec, (len(s.names), 1))))
        elif e == "gust_field":
            amp = (3.0 + 2.0 * u) * GRAM_N

            def gust(t, s, amp=amp):
                out = np.zeros((len(s.names), 3))
                out[:, 1] = amp * np.sin(2 * math.pi * s.position_m[:, 0] / 0.5)
                return out

            hooks.append(("gust", gust))
    return ov, hooks


def _config_for(case: BenchmarkCase):
    from sim_bridge.config import deep_merge, load_sim_config

    ov, hooks = _hidden_overrides(case)
    base = base_overrides()
    drone_extra = ov.pop("drones")
    merged = deep_merge(base, ov)
    for name in merged["drones"]:
        merged["drones"][name].update(drone_extra)
    return load_sim_config(overrides=merged), hooks


def random_walk_references(duration_s: float, rng: np.random.Generator, dt_s: float,
                           segment_s: float = 2.0) -> dict[str, Reference]:
    """Smooth random walks for cf1 and cf2, sampled every ``dt_s``: cf2 stays above cf1 and often right over it;
    cf1 often skims the ground."""
    n_seg = int(math.ceil(duration_s / segment_s)) + 1
    wp = {"cf1": [np.array([0.0, 0.0, 0.4])], "cf2": [np.array([0.3, 0.0, 0.7])]}
    for _ in range(n_seg):
        p1 = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(0.25, 0.8)])
        if rng.random() < 0.3:
            p1[2] = rng.uniform(0.03, 0.08)
        # cf2 flies at an offset from cf1 that stays 0.2-0.5 m above it, so the waypoints and every
        # blend between them keep the bodies apart; about 40 % of the offsets are (nearly) straight above.
        if rng.random() < 0.4:
            lateral = rng.normal(0.0, 0.02, size=2)
        else:
            ang, dist = rng.uniform(0, 2 * math.pi), rng.uniform(0.12, 0.4)
            lateral = dist * np.array([math.cos(ang), math.sin(ang)])
        p2 = p1 + np.array([lateral[0], lateral[1], rng.uniform(0.2, 0.5)])
        wp["cf1"].append(p1)
        wp["cf2"].append(p2)
    return _through_waypoints(wp, duration_s, dt_s, segment_s)


def _through_waypoints(waypoints: dict, duration_s: float, dt_s: float, segment_s: float) -> dict[str, Reference]:
    """References moving from waypoint to waypoint, one every ``segment_s``, on a cosine blend (rest to rest)."""
    t = np.arange(0.0, duration_s + dt_s, dt_s)
    refs = {}
    for name, pts in waypoints.items():
        pts = np.array(pts)
        k = np.minimum((t // segment_s).astype(int), len(pts) - 2)
        s = np.clip((t - k * segment_s) / segment_s, 0.0, 1.0)
        blend = 0.5 - 0.5 * np.cos(math.pi * s)
        dblend = 0.5 * math.pi * np.sin(math.pi * s) / segment_s
        p = pts[k] + (pts[k + 1] - pts[k]) * blend[:, None]
        v = (pts[k + 1] - pts[k]) * dblend[:, None]
        refs[name] = Reference(t, p, v)
    return refs


def swap_references(duration_s: float, rng: np.random.Generator, dt_s: float,
                    segment_s: float = 1.0) -> dict[str, Reference]:
    """cf1 and cf2 swap sides along x again and again; each swap comes to rest for an instant in the
    middle, cf2 0.2-0.4 m straight above cf1 (within ~2 cm laterally): a brief pass under the other
    drone, as in Neural-Swarm's swap flights."""
    half_m = 0.4
    z1 = rng.uniform(0.4, 0.6)
    wp = {"cf1": [np.array([-half_m, 0.0, z1])], "cf2": [np.array([half_m, 0.0, z1 + 0.3])]}
    side = 1.0
    for _ in range(int(math.ceil(duration_s / (2 * segment_s))) + 1):
        dz, lateral = rng.uniform(0.2, 0.4), rng.normal(0.0, 0.02, size=2)
        middle1, middle2 = np.array([0.0, 0.0, z1]), np.array([lateral[0], lateral[1], z1 + dz])
        wp["cf1"] += [middle1, np.array([side * half_m, 0.0, z1])]
        wp["cf2"] += [middle2, np.array([-side * half_m, 0.0, z1 + dz])]
        side = -side
    return _through_waypoints(wp, duration_s, dt_s, segment_s)


def hover_references(duration_s: float, rng: np.random.Generator, dt_s: float) -> dict[str, Reference]:
    """cf1 and cf2 hold one spot each for the whole flight, 0.6 m apart (no wake reaches the other)."""
    z = rng.uniform(0.4, 0.8, size=2)
    wp = {"cf1": [np.array([0.0, 0.0, z[0]])] * 2, "cf2": [np.array([0.6, 0.0, z[1]])] * 2}
    return _through_waypoints(wp, duration_s, dt_s, duration_s + dt_s)


def _references_for(case: BenchmarkCase, duration_s: float, rng: np.random.Generator, dt_s: float):
    if case.kind == "swap":
        return swap_references(duration_s, rng, dt_s)
    if case.kind == "hover":
        return hover_references(duration_s, rng, dt_s)
    return random_walk_references(duration_s, rng, dt_s)


def fly_case(case: BenchmarkCase, duration_s: float = 40.0) -> GeneratedFlight:
    """Fly one case in SwarmSim and return its logs as :class:`FlightData` (source ``"sim"``)."""
    from sim_bridge.commands import SetpointCommand
    from sim_bridge.swarm_sim import Scenario, SwarmSim

    config, hooks = _config_for(case)
    rng = np.random.default_rng(case.seed)
    refs = _references_for(case, duration_s, rng, config.control_dt_s)
    names = list(config.drone_names)
    sim = SwarmSim(config)
    try:
        sim.reset(Scenario(start_position_m={n: tuple(refs[n].position_m[0]) for n in names}, hover_start=True),
                  seed=case.seed)
        for name, hook in hooks:
            sim.add_external_force(name, hook)
        steps = int(duration_s / config.control_dt_s)
        t_log = np.empty(steps)
        pos = np.empty((steps, len(names), 3))
        quat = np.empty((steps, len(names), 4))
        cmd = np.empty((steps, len(names), 4))
        last = {n: (np.asarray(refs[n].position_m[0]), np.array([0.0, 0.0, 0.0, 1.0])) for n in names}
        for k in range(steps):
            t = sim.time_s
            res = sim.step({n: SetpointCommand(*refs[n].at(t)) for n in names})
            for m in res.mocap:
                last[m.drone] = (m.position_m, m.quaternion_xyzw)
            t_log[k] = res.t_s
            for i, n in enumerate(names):
                pos[k, i], quat[k, i] = last[n]
            # the command applied during the step that ended at res.t_s (held over it)
            cmd[k] = res.applied_command_radps2
    finally:
        sim.close()
    kf = np.array([d.params.kf_n_per_radps2 for d in config.drones])
    flights = []
    dt = config.control_dt_s
    for i, n in enumerate(names):
        p = pos[:, i]
        vel = savgol_filter(p, 7, 2, deriv=1, delta=dt, axis=0)
        acc = savgol_filter(p, 11, 2, deriv=2, delta=dt, axis=0) + np.array([0.0, 0.0, 9.81])
        # The logged command passes through the very filter the acceleration estimate applies to the
        # motion (the same Savitzky-Golay second derivative of its double integral), so the nominal log
        # carries no relative lag of its own. For piecewise-constant input the second difference of
        # position at t_k is dt^2 (cmd[k] + cmd[k+1]) / 2, hence the half-step mean before integrating.
        c = cmd[:, i]
        u_mid = 0.5 * (np.vstack([c[:1], c[:-1]]) + c)
        twice = np.cumsum(np.cumsum(u_mid, axis=0) * dt, axis=0) * dt
        u = np.maximum(savgol_filter(twice, 11, 2, deriv=2, delta=dt, axis=0), 0.0)
        flights.append(FlightData.from_rotor_speeds(n, t_log, p, quat[:, i], vel, u, float(kf[i]),
                                                    mass_kg=float(config.drones[i].params.mass_kg), source="sim",
                                                    acceleration_mps2=acc,
                                                    vehicle_type=config.drones[i].vehicle_type))
    return GeneratedFlight(case, tuple(flights), refs)


@dataclasses.dataclass(frozen=True)
class CaseResult:
    case: BenchmarkCase
    verdict: str
    top_effect: Optional[str]
    selected: tuple
    correct: bool
    residual_rms_before_g: float
    residual_rms_after_g: float

    def to_dict(self) -> dict:
        return {"index": self.case.index, "kind": self.case.kind, "hidden": list(self.case.effects),
                "magnitudes": self.case.magnitudes, "seed": self.case.seed, "verdict": self.verdict,
                "top_effect": self.top_effect, "selected": list(self.selected), "correct": self.correct,
                "residual_rms_before_g": self.residual_rms_before_g, "residual_rms_after_g": self.residual_rms_after_g}


def score_case(case: BenchmarkCase, diag: GapDiagnosis) -> CaseResult:
    """Whether the diagnosis of one case is right (see :func:`run_benchmark` for the rules)."""
    selected = tuple(r.effect for r in diag.ranking)
    top = selected[0] if selected else None
    if case.kind == "none":
        ok = diag.verdict == NO_GAP
    elif case.kind == "outside":
        ok = diag.verdict == UNEXPLAINED
    elif case.kind == "two":
        ok = all(any(s in ALIASES.get(e, {e}) for s in selected) for e in case.effects)
    elif case.kind == "swap":
        ok = top == "downwash"  # first by consequence, whatever the motor lag's share of the force variance
    else:
        want = case.effects[0]
        ok = top in ALIASES.get(want, {want}) and diag.verdict in (EXPLAINED, PARTLY)
    return CaseResult(case, diag.verdict, top, selected, bool(ok),
                      diag.gap_before["residual_rms_g"]["total"], diag.gap_after["residual_rms_g"]["total"])


def run_benchmark(n_cases: int = 40, seed: int = 0, duration_s: float = 40.0,
                  params: Optional[GapParams] = None, n_swap: int = 0, n_hover: int = 0,
                  out_dir: Optional[Path] = None, options: Optional[SweepOptions] = None) -> dict:
    """Generate, diagnose and score ``n_cases`` flights, then ``n_swap`` swap and ``n_hover`` hover flights.

    Scoring: a single-effect (or other-shape, or hover) case is correct when the top-ranked effect is
    the hidden one or its alias (see ``ALIASES``: thrust factor / mass offset, motor lag / pose latency);
    a two-effect case when both are selected; a no-effect case when no significant gap is
    reported (anything else is a false alarm); the outside-the-library case when the verdict
    is "unexplained"; a swap case when downwash is ranked first (by consequence).

    One sweep cell per case (:mod:`lingp_mpc_ros.sweep`): results are cached under
    ``out_dir/cells/`` (a temporary folder when None) and run on ``options``' workers.
    """
    cells = benchmark_cells(n_cases, seed, duration_s, params or GapParams(), n_swap, n_hover)
    with contextlib.ExitStack() as stack:
        folder = Path(out_dir) if out_dir is not None else Path(stack.enter_context(tempfile.TemporaryDirectory()))
        done = run_sweep(cells, folder, options or SweepOptions(), label="lingp gap benchmark",
                         describe=lambda c, r: f"{c.name}: {r['verdict']}, top {r['top_effect']}, "
                                               f"{'correct' if r['correct'] else 'WRONG'}")
    return summarize([_case_result(done[c.key]) for c in cells])


#: The parameter files a case cell reads (its GapParams are in its config instead).
CASE_READS = ("sim.yaml", "timing.yaml", "vehicles.yaml")


def benchmark_cells(n_cases: int, seed: int, duration_s: float, params: GapParams, n_swap: int = 0,
                    n_hover: int = 0) -> list[Cell]:
    """The sweep cells of :func:`run_benchmark`: the case, the flight length (s), ``params`` and
    the fingerprint of :data:`CASE_READS` in each config, so a change of any makes new cells."""
    from lingp_mpc_ros.sweep.cell import params_fingerprint

    gap = json.loads(json.dumps(dataclasses.asdict(params)))
    files = params_fingerprint(CASE_READS)
    return [Cell(f"{__name__}:case_cell", {"case": _case_config(case), "duration_s": float(duration_s), "gap": gap,
                                           "params": files}, f"case{case.index}_{case.kind}")
            for case in draw_cases(n_cases, seed, n_swap, n_hover)]


def _case_config(case: BenchmarkCase) -> dict:
    return {"index": case.index, "kind": case.kind, "effects": list(case.effects),
            "magnitudes": dict(case.magnitudes), "seed": int(case.seed)}


def _case_result(d: dict) -> CaseResult:
    case = BenchmarkCase(d["index"], d["kind"], tuple(d["hidden"]), d["magnitudes"], d["seed"])
    return CaseResult(case, d["verdict"], d["top_effect"], tuple(d["selected"]), d["correct"],
                      d["residual_rms_before_g"], d["residual_rms_after_g"])


def case_cell(config: dict, folder: Path, out_dir: Path) -> dict:
    """The sweep cell of one case: fly it, diagnose it, score it (:meth:`CaseResult.to_dict`)."""
    from lingp_mpc_ros.params import build_dataclass

    c = config["case"]
    case = BenchmarkCase(c["index"], c["kind"], tuple(c["effects"]), c["magnitudes"], c["seed"])
    gen = fly_case(case, config["duration_s"])
    return score_case(case, diagnose(list(gen.flights), build_dataclass(GapParams, config["gap"], "benchmark cell"))).to_dict()


def summarize(results: Sequence[CaseResult]) -> dict:
    """Confusion matrix (hidden -> reported top effect), accuracy per kind, false alarms, shrinkage."""
    labels = list(SINGLE_EFFECTS) + ["none"]
    confusion: dict = {}
    for r in results:
        if r.case.kind not in ("single", "none", "shape"):
            continue
        hidden = r.case.effects[0] if r.case.effects else "none"
        if r.case.kind == "shape":
            hidden = "downwash (other shape)"
        got = r.top_effect or ("none" if r.verdict == NO_GAP else "unexplained")
        confusion.setdefault(hidden, {}).setdefault(got, 0)
        confusion[hidden][got] += 1
    by_kind: dict = {}
    for r in results:
        k = by_kind.setdefault(r.case.kind, {"n": 0, "correct": 0})
        k["n"] += 1
        k["correct"] += int(r.correct)
    for k in by_kind.values():
        k["accuracy"] = k["correct"] / k["n"]
    none = [r for r in results if r.case.kind == "none"]
    shrink = [1.0 - r.residual_rms_after_g / r.residual_rms_before_g for r in results
              if r.case.kind in ("single", "two", "shape", "swap", "hover") and r.residual_rms_before_g > 0]
    return {"cases": [r.to_dict() for r in results], "labels": labels, "confusion": confusion,
            "by_kind": by_kind, "false_alarms": sum(r.verdict != NO_GAP for r in none), "no_effect_cases": len(none),
            "median_residual_shrinkage": float(np.median(shrink)) if shrink else float("nan")}
