"""Read a mission bag of the ROS graph and report each phase's tracking (what ``lingp demo`` prints).

The tracking metric is the same as the in-process runner's: the RMS of the lower drone's
z error (odometry z - reference z) over the phase's metric window (m), plus the maximum
|z error|, and the median solve time of its controller over the window (s, wall clock).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Optional

import numpy as np

from lingp_mpc_ros.bag.reader import decode_messages, read_messages
from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.interfaces import odometry_from_msg, status_from_msg, trajectory_reference_from_msg


@dataclasses.dataclass(frozen=True)
class PhaseReport:
    """One phase of the mission with one drone's tracking over its metric window (the pair swap: the lower drone)."""

    name: str
    kind: str
    controller: str
    window_s: tuple[float, float]
    rms_z_error_m: float
    max_abs_z_error_m: float
    solve_time_median_s: float
    t_s: np.ndarray
    z_m: np.ndarray
    z_ref_m: np.ndarray


def phase_reports(bag: Path, lower: str) -> list[PhaseReport]:
    """Every phase announced on ``/mission/phase`` in ``bag``, in order."""
    phases, references, odom, status = [], [], [], []
    topics = ["/mission/phase", f"/{lower}/reference", f"/{lower}/odom", f"/{lower}/status"]
    for message, msg in decode_messages(read_messages(bag, topics=topics)):
        if message.topic == "/mission/phase":
            phases.append(json.loads(msg.data))
        elif message.topic.endswith("/reference"):
            references.append(trajectory_reference_from_msg(msg))
        elif message.topic.endswith("/odom"):
            t_s, p, *_ = odometry_from_msg(msg)
            odom.append((t_s, p[2]))
        else:
            s = status_from_msg(msg)
            status.append((s.t_s, s.solve_time_s))
    if not phases:
        raise DataError(f"{bag}: no /mission/phase messages; is it a mission bag?")
    odom_a = np.array(sorted(set(odom)))
    status_a = np.array(status) if status else np.zeros((0, 2))
    reports = []
    for info in phases:
        ref = _reference_for(references, info["t_start_s"])
        w0, w1 = info["metric_window_s"]
        inside = (odom_a[:, 0] >= w0 - 1e-9) & (odom_a[:, 0] <= w1 + 1e-9) if odom_a.size else np.zeros(0, bool)
        if ref is None or not np.any(inside):
            continue
        t, z = odom_a[inside, 0], odom_a[inside, 1]
        z_ref = ref.at(t)[:, 2]
        err = z - z_ref
        solve = status_a[(status_a[:, 0] >= w0) & (status_a[:, 0] <= w1), 1] if status_a.size else np.zeros(0)
        reports.append(PhaseReport(info["name"], info["kind"], info["controller"], (w0, w1),
                                   float(np.sqrt(np.mean(err ** 2))), float(np.max(np.abs(err))),
                                   float(np.median(solve)) if solve.size else float("nan"), t, z, z_ref))
    return reports


def _reference_for(references, t_start_s: float) -> Optional[object]:
    for ref in references:
        if abs(ref.t0_s - t_start_s) < 1e-6:
            return ref
    return None


def summary_table(reports: list[PhaseReport]) -> str:
    """A plain-text table of the phases."""
    lines = [f"{'phase':<14} {'controller':<14} {'RMS z error':>12} {'max |z err|':>12} {'solve median':>13}"]
    for r in reports:
        lines.append(f"{r.name:<14} {r.controller:<14} {r.rms_z_error_m * 100:>9.2f} cm {r.max_abs_z_error_m * 100:>9.2f} cm "
                     f"{r.solve_time_median_s * 1e3:>10.3f} ms")
    return "\n".join(lines)


def plot_z_tracking(reports: list[PhaseReport], png: Path, title: str, drone: str) -> Path:
    """z of ``drone`` (the one ``reports`` are of) and its reference in every swap phase, against
    time in the window (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    swaps = [r for r in reports if r.kind == "swap"] or reports
    fig, ax = plt.subplots(figsize=(7, 4))
    for r in swaps:
        t = r.t_s - r.window_s[0]
        ax.plot(t, r.z_m, label=f"{r.controller} (RMS {r.rms_z_error_m * 100:.2f} cm)")
    if swaps:
        ax.plot(swaps[0].t_s - swaps[0].window_s[0], swaps[0].z_ref_m, "k--", label="reference")
    ax.set_xlabel("time in the swap window [s]")
    ax.set_ylabel(f"{drone} z [m]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return png
