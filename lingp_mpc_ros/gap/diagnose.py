"""The diagnosis of one flight: where the gap lies, which effects cause it, how far it shrinks.

:func:`diagnose` ties the steps together and returns a :class:`GapDiagnosis`; fractions are
held-out (blocks of the flight the fits never saw, or another flight with ``eval_flights``).

Fractions: the raw held-out residual sum of squares splits into what the chosen effects
explain, what a library-free model still finds in the remainder (systematic but unexplained)
and the rest (noise). ``explained_fraction`` of a ranked effect and ``unexplained_fraction``
are shares of the systematic part, so they add up to 1; ``noise_fraction`` is of the raw sum.

Ranking is by consequence, not by force variance: a fast, zero-mean force (a motor lag's) can
carry much of the residual's variance and still barely move the drone, while a brief strong push
(a neighbour's jet) throws it off its path. Each selected effect is scored by how much it alone,
added to the nominal model, cuts the held-out open-loop position error over the controller's
horizon (``consequence_horizon_s``); effects are ranked by it. With a simulator re-run the first-ranked
effect is also flown alone, which confirms it in closed loop (the others' re-runs could not change the
ranking, and each costs one more copy of the swarm in the re-run's simulation). The error is taken at a high quantile (``consequence_quantile``) over
the start rows, not as a mean: a pass under another drone or a dip to the ground lasts a few
percent of a flight and is what throws the drone off its path; a mean dilutes it. The
force-variance share stays in the report as a second column.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Optional, Sequence

import numpy as np

from lingp_mpc_ros.flightdata import FlightData, FlightDataParams
from lingp_mpc_ros.gap.config import GapParams
from lingp_mpc_ros.gap.dataset import GRAM_N, GapData, build_gap_data
from lingp_mpc_ros.gap.effects import CandidateEffect, FittedEffect
from lingp_mpc_ros.gap.openloop import kstep_position_error_m, kstep_rms_m
from lingp_mpc_ros.gap.selection import select_effects
from lingp_mpc_ros.gap.structure import explained_fraction, fit_structure
from lingp_mpc_ros.gap.transfer import transferable
from lingp_mpc_ros.gap.where import locate_regions

NO_GAP = "no_significant_gap"
EXPLAINED = "explained"
PARTLY = "partly_explained"
UNEXPLAINED = "unexplained"


@dataclasses.dataclass(frozen=True)
class RankedEffect:
    """One selected effect in the attribution.

    Attributes
    ----------
    effect
        Effect name; ``aliases`` lists effects it cannot be told apart from.
    explained_fraction
        Its share of the systematic held-out residual.
    explained_raw_fraction
        Its share of the raw held-out residual sum of squares.
    params, params_std
        Fitted parameters and their standard errors (names carry the units).
    z
        Presence: largest gain over its standard error.
    openloop_before_cm, openloop_alone_cm
        Held-out open-loop position error (cm) over ``consequence_horizon_s`` at the
        ``consequence_quantile`` of the start rows, of the nominal model and of the nominal model
        plus this effect alone.
    tracking_alone_cm
        Sim-vs-real tracking difference RMS (cm) with this effect alone (NaN without a re-run, and for
        every effect but the first-ranked: the open-loop error ranks, so their re-runs are not flown).
    """

    effect: str
    explained_fraction: float
    explained_raw_fraction: float
    params: dict
    params_std: dict
    z: float
    summary: str
    aliases: tuple
    openloop_before_cm: float = float("nan")
    openloop_alone_cm: float = float("nan")
    tracking_alone_cm: float = float("nan")

    @property
    def openloop_gain_cm(self) -> float:
        """How much this effect alone cuts the open-loop position error (cm): the ranking key."""
        return self.openloop_before_cm - self.openloop_alone_cm

    def to_dict(self) -> dict:
        return dataclasses.asdict(self) | {"aliases": list(self.aliases), "openloop_gain_cm": self.openloop_gain_cm}


@dataclasses.dataclass(frozen=True)
class GapDiagnosis:
    """Everything the report shows. ``fitted`` holds the models (for re-running the simulation)."""

    flights: tuple
    sources: tuple
    rows: int
    held_out_rows: int
    where: tuple
    ranking: tuple
    unexplained_fraction: float
    noise_fraction: float
    systematic_fraction: float
    significant: bool
    verdict: str
    message: str
    gap_before: dict
    gap_after: dict
    candidates: tuple
    fitted: tuple
    evaluation: str
    consequence_horizon_s: float = float("nan")
    consequence_quantile: float = float("nan")
    notes: tuple = ()
    vehicles: tuple = ()

    def to_dict(self) -> dict:
        return {
            "flights": list(self.flights), "sources": list(self.sources), "rows": self.rows,
            "held_out_rows": self.held_out_rows, "evaluation": self.evaluation,
            "verdict": self.verdict, "message": self.message, "significant": self.significant,
            "where": [r.to_dict() for r in self.where],
            "ranking": [r.to_dict() for r in self.ranking],
            "unexplained_fraction": self.unexplained_fraction, "noise_fraction": self.noise_fraction,
            "systematic_fraction": self.systematic_fraction,
            "gap_before": self.gap_before, "gap_after": self.gap_after,
            "candidates": [dataclasses.asdict(c) for c in self.candidates],
            "consequence_horizon_s": self.consequence_horizon_s, "consequence_quantile": self.consequence_quantile,
            "notes": list(self.notes), "vehicles": [dict(v) for v in self.vehicles],
        }

    @property
    def top_effect(self) -> Optional[str]:
        return self.ranking[0].effect if self.ranking else None


def gap_metrics(data: GapData, force_n: Optional[np.ndarray], rows: np.ndarray,
                horizons: Sequence[int]) -> dict:
    """Residual-force RMS (g, per channel and total) and k-step open-loop RMS (cm) over ``rows``."""
    r = data.residual_n if force_n is None else data.residual_n - force_n
    r = r[rows] / GRAM_N
    rms = np.sqrt(np.mean(r * r, axis=0)) if r.size else np.full(3, np.nan)
    kstep = kstep_rms_m(data, horizons, force_n, rows)
    return {"residual_rms_g": {"x": float(rms[0]), "y": float(rms[1]), "z": float(rms[2]),
                               "total": float(np.sqrt(np.sum(rms ** 2)))},
            "kstep_rms_cm": {str(k): v * 100.0 for k, v in kstep.items()}}


def predict_effects(fitted: Sequence[FittedEffect], data: GapData) -> np.ndarray:
    """Sum of the fitted effects' forces (N, 3) on ``data``."""
    out = np.zeros((len(data), 3))
    for f in fitted:
        out += f.predict(data)
    return out


def diagnose(flights: Sequence[FlightData], params: Optional[GapParams] = None,
             eval_flights: Optional[Sequence[FlightData]] = None,
             library: Optional[Sequence[CandidateEffect]] = None,
             fd_params: Optional[FlightDataParams] = None,
             tracking: Optional[Callable[[Sequence[Sequence[FittedEffect]]], Sequence[float]]] = None,
             notes: Sequence[str] = (), data: Optional[GapData] = None) -> GapDiagnosis:
    """Diagnose the sim-to-real gap of one flight.

    Parameters
    ----------
    flights
        Every drone of one flight (shared clock).
    eval_flights
        Another flight to evaluate on (cross-flight validation): fit on all of ``flights``, score
        on the held-out blocks of ``eval_flights`` (its training blocks serve only the library-free
        model, which measures what the library leaves unexplained there). Default: held-out blocks
        of ``flights``.
    library
        Candidate effects (default: :func:`~lingp_mpc_ros.gap.effects.default_library`).
    tracking
        Optional callable (sets of fitted effects) -> per set, the sim-vs-real tracking difference RMS (m)
        of a simulator re-run with those effects (e.g. :meth:`lingp_mpc_ros.gap.simrun.TrackingRerun.fly`;
        it need not fly a set of forces twice); called once, with no effects (``gap_before``), all
        (``gap_after``) and the first-ranked alone.
    notes
        Lines for the report (e.g. why the re-run was skipped).
    data
        The rows of ``flights`` (:func:`~lingp_mpc_ros.gap.dataset.build_gap_data` with ``params`` and
        ``fd_params``), if the caller has built them already.
    """
    params = params or GapParams()
    data = build_gap_data(flights, params, fd_params) if data is None else data
    evaluation = "held-out blocks"
    if eval_flights is not None:
        data = data.with_test(np.zeros(len(data), dtype=bool))
        evaluation = "other flight"
    where = locate_regions(data, params)
    sel = select_effects(data, params, library)
    # on another flight, what carries over: the terms this flight determines (see gap.transfer)
    fitted = list(sel.effects) if eval_flights is None else transferable(sel.effects, data, params)
    # scored on held-out blocks: of this flight, or of the other one (whose training blocks only
    # serve the library-free model's search of what the library leaves there)
    ev_data = data if eval_flights is None else build_gap_data(eval_flights, params, fd_params)
    target = ev_data.residual_n
    test = ev_data.test
    lib_pred = predict_effects(fitted, ev_data)
    gains = []
    running = np.zeros_like(target)
    ev_prev = 0.0
    for f in fitted:
        running = running + f.predict(ev_data)
        ev_now = explained_fraction(target, running, test)
        gains.append(ev_now - ev_prev)
        ev_prev = ev_now
    ev_lib = ev_prev
    # library-free search in what the effects leave, trained on the scored flight's training blocks
    rest_pred = fit_structure(ev_data, target - lib_pred, params)
    ev_rest = max(explained_fraction(target, lib_pred + rest_pred, test) - ev_lib, 0.0)
    systematic = max(ev_lib, 0.0) + ev_rest
    ss_rows = np.sum(target[test] ** 2) / max(int(test.sum()), 1)
    systematic_rms_g = float(np.sqrt(max(systematic, 0.0) * ss_rows)) / GRAM_N
    significant = (systematic >= params.significant_gap_fraction
                   and systematic_rms_g >= params.significant_gap_rms_g)
    if not significant:
        fitted_report: list = []
        gains = []
        unexplained = 0.0
        verdict = NO_GAP
        message = (f"no significant gap: the systematic part is {systematic:.1%} of the held-out residual "
                   f"({systematic_rms_g:.2f} g RMS), below the thresholds "
                   f"({params.significant_gap_fraction:.0%}, {params.significant_gap_rms_g} g)")
    else:
        fitted_report = fitted
        unexplained = ev_rest / systematic if systematic > 0 else 1.0
        if not fitted or unexplained > params.unexplained_verdict_fraction:
            verdict = UNEXPLAINED
            message = (f"no candidate explains the residual: {unexplained:.0%} of its systematic part "
                       "is unexplained by the library" + (f" (best: {fitted[0].name})" if fitted else ""))
        elif unexplained > params.partly_verdict_fraction:
            verdict = PARTLY
            message = f"partly explained by {', '.join(f.name for f in fitted)}; {unexplained:.0%} unexplained"
        else:
            verdict = EXPLAINED
            message = f"explained by {', '.join(f.name for f in fitted)}"
    before = gap_metrics(ev_data, None, test, params.horizons_steps)
    after = gap_metrics(ev_data, predict_effects(fitted_report, ev_data), test, params.horizons_steps)
    k = consequence_steps(ev_data, params.consequence_horizon_s)
    nominal_cm = openloop_quantile_cm(ev_data, k, None, test, params.consequence_quantile)
    ranked = []
    for f, g in zip(fitted_report, gains):
        alone_cm = openloop_quantile_cm(ev_data, k, f.predict(ev_data), test, params.consequence_quantile)
        ranked.append(RankedEffect(f.name, float(g / systematic) if systematic > 0 else 0.0, float(g), f.params(),
                                   f.params_std(), f.gain_z(), f.effect.summary, tuple(f.effect.aliases),
                                   nominal_cm, alone_cm))
    ranking = tuple(sorted(ranked, key=lambda r: -np.nan_to_num(r.openloop_gain_cm, nan=-np.inf)))
    if tracking is not None:
        # The re-run confirms the effect named as the cause in closed loop. The others' re-runs could not
        # change the ranking (the open-loop error ranks) and would cost one more copy of the swarm each.
        top = [f for f in fitted_report if ranking and f.name == ranking[0].effect]
        none_m, all_m, top_m = tracking([[], fitted_report, top])
        before["tracking_rms_cm"], after["tracking_rms_cm"] = none_m * 100.0, all_m * 100.0
        if ranking:
            ranking = (dataclasses.replace(ranking[0], tracking_alone_cm=top_m * 100.0),) + ranking[1:]
    if verdict in (EXPLAINED, PARTLY):  # name the effects in the order of their consequence
        message = message.replace(", ".join(f.name for f in fitted), ", ".join(r.effect for r in ranking), 1)
    return GapDiagnosis(
        flights=tuple(f.name for f in flights), sources=tuple(f.source for f in flights), rows=len(data),
        held_out_rows=int(test.sum()), where=tuple(where), ranking=ranking,
        unexplained_fraction=float(unexplained) if significant else 0.0,
        noise_fraction=float(1.0 - systematic), systematic_fraction=float(systematic), significant=bool(significant),
        verdict=verdict, message=message, gap_before=before, gap_after=after,
        candidates=tuple(sel.scores), fitted=tuple(fitted_report), evaluation=evaluation,
        consequence_horizon_s=float(k * np.median(ev_data.dt_s)), consequence_quantile=params.consequence_quantile,
        notes=tuple(notes),
        vehicles=tuple({"drone": f.name, "type": f.vehicle_type or "unknown", "mass_kg": float(f.mass_kg),
                        "nominal_motor_lag_s": float(lag)} for f, lag in zip(flights, data.nominal_lag_s)))


def openloop_quantile_cm(data: GapData, k: int, force_n: Optional[np.ndarray], rows: np.ndarray,
                         quantile: float) -> float:
    """``quantile`` of the k-step open-loop position error (cm) over the start rows ``rows`` (NaN if none)."""
    e = kstep_position_error_m(data, k, force_n, rows)
    return float(np.quantile(e, quantile)) * 100.0 if e.size else float("nan")


def consequence_steps(data: GapData, horizon_s: float) -> int:
    """Rows spanning ``horizon_s`` at the flight's median sample step (at least 1)."""
    return max(1, int(round(horizon_s / float(np.median(data.dt_s)))))
