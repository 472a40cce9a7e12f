"""Writing a diagnosis: ``report.json``, ``report.md`` and plots (residual map, before/after bars)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import numpy as np

from lingp_mpc_ros.gap.dataset import GRAM_N, GapData
from lingp_mpc_ros.gap.diagnose import GapDiagnosis
from lingp_mpc_ros.gap.features import nearest_above


def _clean(obj):
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def write_json(path: Path, payload: dict) -> Path:
    path.write_text(json.dumps(_clean(payload), indent=2), encoding="utf-8")
    return path


def markdown(diag: GapDiagnosis, cross: Optional[dict] = None) -> str:
    """The human-readable report."""
    lines = [f"# Sim-to-real gap: {', '.join(diag.flights)}", "",
             f"Sources: {', '.join(diag.sources)}; {diag.rows} airborne rows, {diag.held_out_rows} held out "
             f"({diag.evaluation}).", "",
             "Vehicles: " + ", ".join(f"{v['drone']} {v['type']} {v['mass_kg'] * 1e3:.0f} g" for v in diag.vehicles)
             + "; known motor lag in the nominal model: "
             + ", ".join(f"{v['drone']} {v.get('nominal_motor_lag_s', 0.0) * 1e3:.0f} ms" for v in diag.vehicles) + ".",
             "", f"**Verdict: {diag.verdict}** — {diag.message}.", "", "## Where", ""]
    if diag.where:
        lines += [f"- {r.sentence()} (z = {r.z:.1f})" for r in diag.where]
    else:
        lines.append("- no region differs from the rest by the reporting thresholds")
    horizon = f"{diag.consequence_horizon_s:.2f} s (q{diag.consequence_quantile:.2f})"
    lines += ["", "## Which (ranked by consequence, held out)", "",
              f"| rank | effect | {horizon} open-loop position error alone [cm] | tracking re-run alone [cm] | "
              "share of systematic force residual | parameters (± 1 s.e.) | z |", "|---|---|---|---|---|---|---|"]
    for i, r in enumerate(diag.ranking, 1):
        ps = ", ".join(f"{k} = {v:.4g} ± {r.params_std.get(k, float('nan')):.2g}" for k, v in r.params.items())
        alias = f" (≡ {', '.join(r.aliases)})" if r.aliases else ""
        track = f"{r.tracking_alone_cm:.2f}" if np.isfinite(r.tracking_alone_cm) else "-"
        lines.append(f"| {i} | {r.effect}{alias} | {r.openloop_before_cm:.2f} -> {r.openloop_alone_cm:.2f} | {track} | "
                     f"{r.explained_fraction:.1%} | {ps} | {r.z:.1f} |")
    lines += [""] + [f"{i}. {why_ranked(r, horizon, diag.gap_before.get('tracking_rms_cm'))}"
                     for i, r in enumerate(diag.ranking, 1)]
    lines += ["", f"Unexplained share of the systematic residual: {diag.unexplained_fraction:.1%}; "
              f"systematic part {diag.systematic_fraction:.1%} of the raw held-out residual, "
              f"noise {diag.noise_fraction:.1%}.", "", "## How far it shrinks", "",
              "| metric | before | after |", "|---|---|---|"]
    for ch, v in diag.gap_before["residual_rms_g"].items():
        lines.append(f"| residual force RMS {ch} [g] | {v:.2f} | {diag.gap_after['residual_rms_g'][ch]:.2f} |")
    for k, v in diag.gap_before["kstep_rms_cm"].items():
        lines.append(f"| {k}-step open-loop position error RMS [cm] | {v:.3f} | {diag.gap_after['kstep_rms_cm'][k]:.3f} |")
    if "tracking_rms_cm" in diag.gap_before:
        lines.append(f"| sim-vs-real tracking difference RMS [cm] | {diag.gap_before['tracking_rms_cm']:.2f} | "
                     f"{diag.gap_after['tracking_rms_cm']:.2f} |")
    if cross:
        lines += ["", "## Cross-flight validation", "", f"Fitted on {cross['fit_on']}, evaluated on {cross['eval_on']}:",
                  f"residual RMS {cross['before_g']:.2f} g -> {cross['after_g']:.2f} g."]
    if diag.notes:
        lines += [""] + [f"Note: {n}." for n in diag.notes]
    lines += ["", "Candidates per round (held-out gain, z):", ""]
    lines += [f"- round {c.round}: {c.effect} {c.explained_gain:+.3f}, z = {c.z:.1f}{' (chosen)' if c.accepted else ''}"
              for c in diag.candidates]
    return "\n".join(lines) + "\n"


def why_ranked(r, horizon: str, tracking_before_cm: Optional[float]) -> str:
    """One line: what the effect does to the flight (the ranking key) and its share of the force variance."""
    cut = r.openloop_gain_cm
    line = (f"{r.effect}: added alone to the nominal model it {'cuts' if cut >= 0 else 'raises'} the {horizon} "
            f"open-loop position error from {r.openloop_before_cm:.2f} to {r.openloop_alone_cm:.2f} cm "
            f"({abs(cut):.2f} cm)")
    if tracking_before_cm is not None and np.isfinite(r.tracking_alone_cm):
        line += f"; the sim-vs-real tracking difference goes from {tracking_before_cm:.2f} to {r.tracking_alone_cm:.2f} cm"
    elif tracking_before_cm is not None:
        line += "; not re-run alone (the open-loop error ranks; only the first-ranked effect is flown alone)"
    return line + f"; it carries {r.explained_fraction:.0%} of the systematic force variance."


def plot_residual_map(data: GapData, path: Path) -> Path:
    """z residual over the nearest neighbour's relative position (several drones) or over height (one drone)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    r = data.residual_n[:, 2] / GRAM_N
    if data.neighbour_d_m.shape[1] > 0:
        dz, lateral = nearest_above(data)  # with several neighbours: the one whose wake can reach self
        sc = ax.scatter(lateral, dz, c=np.clip(r, -10, 10), s=3, cmap="coolwarm")
        ax.set_xlabel("lateral distance to neighbour [m]")
        ax.set_ylabel("neighbour height above self d_z [m]")
        ax.set_xlim(0, 0.5)
    else:
        sc = ax.scatter(data.height_m, data.velocity_mps[:, 2], c=np.clip(r, -10, 10), s=3, cmap="coolwarm")
        ax.set_xlabel("height above ground [m]")
        ax.set_ylabel("v_z [m/s]")
    fig.colorbar(sc, ax=ax, label="z residual force [g]")
    ax.set_title("nominal-model residual")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_before_after(diag: GapDiagnosis, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [f"RMS {c} [g]" for c in diag.gap_before["residual_rms_g"]]
    before = list(diag.gap_before["residual_rms_g"].values())
    after = list(diag.gap_after["residual_rms_g"].values())
    for k in diag.gap_before["kstep_rms_cm"]:
        labels.append(f"{k}-step [cm]")
        before.append(diag.gap_before["kstep_rms_cm"][k])
        after.append(diag.gap_after["kstep_rms_cm"][k])
    x = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.bar(x - 0.2, before, 0.4, label="nominal")
    ax.bar(x + 0.2, after, 0.4, label="with selected effects")
    ax.set_xticks(x, labels, rotation=30, ha="right")
    ax.legend()
    ax.set_title("held-out gap before / after")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_report(diag: GapDiagnosis, data: GapData, out_dir, cross: Optional[dict] = None,
                 plots: bool = True) -> dict:
    """Write report.json, report.md and the plots into ``out_dir``; returns the JSON payload."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    payload = diag.to_dict()
    if cross:
        payload["cross_flight"] = cross
    write_json(out / "report.json", payload)
    (out / "report.md").write_text(markdown(diag, cross), encoding="utf-8")
    if plots:
        plot_residual_map(data, out / "residual_map.png")
        plot_before_after(diag, out / "before_after.png")
    return payload
