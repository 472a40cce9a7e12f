"""Tracking, timing and safety metrics of one flight (the numbers ``lingp fly`` prints)."""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class FlightLog:
    """Arrays sampled at every control instant t_k = k dt, k = 0..K (true simulator state).

    Attributes
    ----------
    t_s
        (K+1,) sim time (s).
    names
        Drone names (column order of the per-drone arrays).
    position_m, reference_m
        (K+1, n, 3) true and reference positions (m, world).
    rpy_rad
        (K+1, n, 3) true roll, pitch, yaw (rad).
    command_sq
        (K, n, 4) squared rotor speeds the controllers sent ((rad/s)^2); NaN for PID-flown drones.
    step_time_s
        (K, n) wall time of each controller step (s).
    solver_failed, fallback_lqr, nominal_fallback, hold
        (K, n) per-step flags: the QP ran and missed its tolerance, the LQR was used, nominal MPC
        replaced LinMPC-LinGP, the hover command was held (all false for PID-flown drones).
    """

    t_s: np.ndarray
    names: tuple[str, ...]
    position_m: np.ndarray
    reference_m: np.ndarray
    rpy_rad: np.ndarray
    command_sq: np.ndarray
    step_time_s: np.ndarray
    solver_failed: np.ndarray
    fallback_lqr: np.ndarray
    nominal_fallback: np.ndarray
    hold: np.ndarray


@dataclasses.dataclass(frozen=True)
class FlightMetrics:
    """Metrics of one flight.

    Attributes
    ----------
    rms_z_error_m
        Tracking metric: RMS over the metric window (for the swap: from the start of the
        exchange to the end of the final hold) of the LOWER drone's z error z - z_ref (true
        position, control-rate samples), m.
    max_abs_z_error_m
        Max |z - z_ref| of the lower drone over the same window, m.
    mean_pos_error_m
        Mean of |p - p_ref| over the window and over all drones, m.
    step_time_median_s, step_time_p95_s
        Wall time of one controller step (state in -> command out; for the MPC including the
        LinGP/neighbour handling and the QP; for ``pid`` only building the setpoint, the PID
        runs inside the simulator), over all drones and steps, s.
    solver_failures
        Controller steps whose QP did not meet its tolerance (``success`` false), all drones.
    lqr_fallbacks, nominal_fallbacks, hold_steps
        Steps that used the clamped LQR, that fell back to nominal MPC (LinGP stale or
        invalid), that held the hover command (state not finite).
    min_separation_m
        Smallest distance between any two drones over the whole flight (true positions,
        control-rate samples), m.
    max_tilt_rad
        Largest |roll| or |pitch| of any drone over the whole flight, rad.
    max_command_sq
        Largest squared rotor speed commanded by a controller ((rad/s)^2); NaN for ``pid``.
    duration_s, wall_time_s, real_time_factor
        Sim time flown (s), wall time of the loop (s), and their ratio (> 1: faster than real time).
    rms_z_error_by_drone_m
        Drone name -> RMS z error over the metric window, m (``rms_z_error_m`` is the lower drone's entry).
    worst_rms_z_error_m
        The largest entry of ``rms_z_error_by_drone_m``: the worst-tracked drone of the swarm, m.
    """

    rms_z_error_m: float
    max_abs_z_error_m: float
    mean_pos_error_m: float
    step_time_median_s: float
    step_time_p95_s: float
    solver_failures: int
    lqr_fallbacks: int
    nominal_fallbacks: int
    hold_steps: int
    min_separation_m: float
    max_tilt_rad: float
    max_command_sq: float
    duration_s: float
    wall_time_s: float
    real_time_factor: float
    rms_z_error_by_drone_m: dict = dataclasses.field(default_factory=dict)
    worst_rms_z_error_m: float = float("nan")

    def to_dict(self) -> dict:
        def plain(v):
            if isinstance(v, dict):
                return {k: float(x) for k, x in v.items()}
            return float(v) if isinstance(v, float) else int(v)

        return {k: plain(v) for k, v in dataclasses.asdict(self).items()}


def compute_metrics(log: FlightLog, lower: str, window_s: tuple[float, float], wall_time_s: float) -> FlightMetrics:
    """Metrics of ``log``; tracking over ``window_s`` (s, inclusive), about drone ``lower``."""
    i_low = log.names.index(lower)
    sel = (log.t_s >= window_s[0] - 1e-9) & (log.t_s <= window_s[1] + 1e-9)
    err = log.position_m[sel] - log.reference_m[sel]
    ez = err[:, i_low, 2]
    rms_by_drone = {name: float(np.sqrt(np.mean(err[:, i, 2] ** 2))) for i, name in enumerate(log.names)}
    n = len(log.names)
    seps = [np.linalg.norm(log.position_m[:, i] - log.position_m[:, j], axis=1)
            for i in range(n) for j in range(i + 1, n)]
    steps = log.step_time_s.ravel()
    cmd = log.command_sq[np.isfinite(log.command_sq)]
    duration = float(log.t_s[-1] - log.t_s[0])
    return FlightMetrics(
        rms_z_error_m=float(np.sqrt(np.mean(ez ** 2))),
        max_abs_z_error_m=float(np.max(np.abs(ez))),
        mean_pos_error_m=float(np.mean(np.linalg.norm(err, axis=2))),
        step_time_median_s=float(np.median(steps)),
        step_time_p95_s=float(np.percentile(steps, 95)),
        solver_failures=int(np.sum(log.solver_failed)),
        lqr_fallbacks=int(np.sum(log.fallback_lqr)),
        nominal_fallbacks=int(np.sum(log.nominal_fallback)),
        hold_steps=int(np.sum(log.hold)),
        min_separation_m=float(min(np.min(s) for s in seps)) if seps else float("inf"),
        max_tilt_rad=float(np.max(np.abs(log.rpy_rad[:, :, 0:2]))),
        max_command_sq=float(np.max(cmd)) if cmd.size else float("nan"),
        duration_s=duration,
        wall_time_s=float(wall_time_s),
        real_time_factor=duration / wall_time_s if wall_time_s > 0 else float("inf"),
        rms_z_error_by_drone_m=rms_by_drone,
        worst_rms_z_error_m=max(rms_by_drone.values()),
    )
