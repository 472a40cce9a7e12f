"""Causal operations along each gap-free segment of a :class:`GapData` (rows are in time order)."""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from lingp_mpc_ros.gap.dataset import GapData


def lowpass(data: GapData, values: np.ndarray, time_constant_s: float) -> np.ndarray:
    """First-order lag of ``values`` (N,) per segment, exact for a signal held over each sample step.

    Starts at the first value of each segment (no transient from zero).
    """
    out = np.array(values, dtype=float, copy=True)
    if time_constant_s <= 0:
        return out
    for seg, dt_s in zip(data.segment_slices(), data.segment_median_dt_s()):
        x = out[seg]
        if x.size < 2:
            continue
        alpha = float(np.exp(-dt_s / time_constant_s))
        # y[k] = alpha y[k-1] + (1 - alpha) x[k-1], y[0] = x[0]: in lfilter's transposed form
        # y[0] is the initial state itself, so the state that starts at rest is x[0].
        y, _ = lfilter([0.0, 1.0 - alpha], [1.0, -alpha], x, zi=[x[0]])
        out[seg] = y
    return out


def delayed(data: GapData, values: np.ndarray, delay_s: float) -> np.ndarray:
    """``values(t - delay_s)`` (N,) by linear interpolation within each segment (held at its start)."""
    out = np.array(values, dtype=float, copy=True)
    if delay_s <= 0:
        return out
    for seg in data.segment_slices():
        t = data.t_s[seg]
        out[seg] = np.interp(t - delay_s, t, values[seg])
    return out


def moving_average(data: GapData, values: np.ndarray, window_s: float) -> np.ndarray:
    """Centred moving average of ``values`` (N,) or (N, C) per segment over ``window_s`` seconds."""
    v = np.asarray(values, dtype=float)
    out = np.empty_like(v)
    for seg, dt_s in zip(data.segment_slices(), data.segment_median_dt_s()):
        x = v[seg]
        n = max(1, int(round(window_s / max(float(dt_s), 1e-6))))
        n = min(n | 1, x.shape[0] if x.shape[0] % 2 else max(x.shape[0] - 1, 1))
        kernel = np.ones(n) / n
        pad = n // 2
        if x.ndim == 1:
            xp = np.pad(x, (pad, pad), mode="edge")
            out[seg] = np.convolve(xp, kernel, mode="valid")
        else:
            xp = np.pad(x, ((pad, pad), (0, 0)), mode="edge")
            out[seg] = np.stack([np.convolve(xp[:, c], kernel, mode="valid") for c in range(x.shape[1])], axis=1)
    return out
