"""The figures of ``lingp table``: z tracking per dz (tracking.png), the BO curve (bo_curve.png) and
the swarm tables' z errors (table_<scenario>.png)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")  # files only; no display on CI
    import matplotlib.pyplot as plt

    return plt


def plot_tracking(result, path: Path) -> None:
    """One panel per dz: the lower drone's z (seed 0) for every row, and the reference."""
    from lingp_mpc_ros.experiments.table import ROWS

    plt = _pyplot()
    dzs = result.params.dz_m
    fig, axes = plt.subplots(1, len(dzs), figsize=(4.2 * len(dzs), 3.6), sharey=False, squeeze=False)
    for ax, dz in zip(axes[0], dzs):
        traces = result.z_traces.get(dz, {})
        ref_drawn = False
        for spec in ROWS:
            if spec.key not in traces:
                continue
            t, z, z_ref = traces[spec.key]
            if not ref_drawn:
                ax.plot(t, z_ref, "k--", lw=1.2, label="reference")
                ref_drawn = True
            ax.plot(t, z, lw=1.0, label=spec.label)
        ax.set_title(f"dz = {dz:g} m")
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("lower drone z (m)")
    axes[0][-1].legend(fontsize=7, loc="lower left")
    fig.suptitle(f"Swap, preset {result.preset}, seed 0")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_bo_curve(result, path: Path) -> None:
    """Swap RMS z error at eval_dz_m after each episode: BO vs random, mean +- std over seeds."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    for strategy, colour, label in (("ucb", "C0", "BO (GP-UCB, Algorithm 1)"), ("random", "C1", "random sampling")):
        runs = result.bo_runs.get(strategy, [])
        if not runs:
            continue
        curves = np.array([[result.nominal_eval_m[s]] + list(r.eval_costs) for s, r in enumerate(runs)]) * 1e3
        x = np.arange(curves.shape[1])
        mean = curves.mean(axis=0)
        std = curves.std(axis=0, ddof=1) if curves.shape[0] > 1 else np.zeros_like(mean)
        for c in curves:
            ax.plot(x, c, color=colour, alpha=0.25, lw=0.8)
        ax.plot(x, mean, color=colour, lw=2.0, label=f"{label} (n = {curves.shape[0]})")
        ax.fill_between(x, mean - std, mean + std, color=colour, alpha=0.2)
    ax.set_xlabel("episode (0 = nominal, no force model)")
    ax.set_ylabel(f"swap RMS z error at dz = {result.params.eval_dz_m:g} m (mm)")
    ax.set_title(f"Sampling: BO vs random, preset {result.preset}")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_swarm_tracking(traces: dict, title: str, path: Path) -> None:
    """One panel per drone: z - z_ref (mm) over time for every row; ``traces`` maps a row's label to
    the arrays of its cell's trace.npz (t_s (K,), names (n,), z_m and z_ref_m (K, n), metric_window_s)."""
    plt = _pyplot()
    first = next(iter(traces.values()))
    names = [str(n) for n in first["names"]]
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.6), sharey=True, squeeze=False)
    for i, (ax, name) in enumerate(zip(axes[0], names)):
        for label, tr in traces.items():
            ax.plot(tr["t_s"], (tr["z_m"][:, i] - tr["z_ref_m"][:, i]) * 1e3, lw=1.0, label=label)
        ax.axvspan(*first["metric_window_s"], color="0.9", zorder=0)
        ax.set_title(name)
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("z - z_ref (mm); shaded: metric window")
    axes[0][-1].legend(fontsize=7, loc="lower left")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
