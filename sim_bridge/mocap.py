"""Motion-capture stand-in: poses sampled at ``rate_hz``, with noise, dropouts and latency.

A pose is measured at physics step k (a multiple of the mocap period) and delivered at
step k + L, L = round(latency_s * physics_rate_hz): the latency is quantized to whole
physics steps and :attr:`MocapStream.latency_s` reports the effective value. Noise is
white: Gaussian position noise and a rotation by a Gaussian rotation vector. Each sample
is dropped independently with probability ``dropout_prob``. All randomness comes from the
generator handed to :meth:`MocapStream.reset` (drawn in blocks, :mod:`sim_bridge.noise`).
"""

from __future__ import annotations

from collections import deque
from typing import NamedTuple

import numpy as np
from scipy.special import ndtri

from sim_bridge.config import MocapParams
from sim_bridge.noise import NormalBlocks


class MocapSample(NamedTuple):
    """One delivered pose.

    Attributes
    ----------
    drone
        Drone name.
    stamp_s
        Time the pose was true (s, sim time).
    arrival_s
        Time the pose was delivered (s); ``arrival_s - stamp_s`` is the latency.
    position_m
        (3,) measured position (m, world).
    quaternion_xyzw
        (4,) measured attitude (x, y, z, w).
    """

    drone: str
    stamp_s: float
    arrival_s: float
    position_m: np.ndarray
    quaternion_xyzw: np.ndarray


class MocapStream:
    """Mocap samples for a swarm; :meth:`on_physics_step` is called after every physics step."""

    def __init__(self, params: MocapParams, names: tuple[str, ...], physics_rate_hz: float) -> None:
        self.params = params
        self.names = names
        self.physics_rate_hz = physics_rate_hz
        self.period_steps = int(round(physics_rate_hz / params.rate_hz))
        self.latency_steps = int(round(params.latency_s * physics_rate_hz))
        self._drop_threshold = float(ndtri(params.dropout_prob)) if params.dropout_prob > 0 else -np.inf
        self._queue: deque = deque()
        self._kernel = None
        self.reset(np.random.default_rng(0))

    def use_kernel(self, kernel) -> None:
        """Measure with the simulator's compiled kernel (:class:`sim_bridge.kernel.EffectsKernel`), which
        reads the true pose itself: :meth:`on_physics_step` then ignores its pose arguments."""
        self._kernel = kernel

    @property
    def latency_s(self) -> float:
        """Effective latency (s) after rounding to physics steps."""
        return self.latency_steps / self.physics_rate_hz

    def reset(self, rng: np.random.Generator) -> None:
        self._queue.clear()
        self._noise = NormalBlocks(rng, (len(self.names), 7), rotvec_std_rad=self.params.angle_std_rad,
                                   rotvec_columns=slice(3, 6), matrices=self._kernel is None)

    def on_physics_step(self, step: int, position_m: np.ndarray | None,
                        quaternion_xyzw: np.ndarray | None) -> list[MocapSample]:
        """Measure at step ``step`` if due and return the samples whose arrival is this step.

        The pose: (N, 3) positions and (N, 4) quaternions of the true state (None with a kernel).
        """
        if not self.params.enabled:
            return []
        if step % self.period_steps == 0:
            self._measure(step, position_m, quaternion_xyzw)
        out: list[MocapSample] = []
        while self._queue and self._queue[0][0] <= step:
            out.extend(self._queue.popleft()[1])
        return out

    def _measure(self, step: int, position_m: np.ndarray, quaternion_xyzw: np.ndarray) -> None:
        p = self.params
        # Draw every stream every time so that switching one noise on or off does not shift the others.
        # Columns 0-2 position noise, 3-5 rotation vector, 6 dropout: P(Z < ndtri(p)) = p.
        if self._kernel is not None:
            pos, quat, flags = self._kernel.mocap(self._noise, p.position_std_m, self._drop_threshold)
            kept = [i for i, k in enumerate(flags) if k]
        else:
            # The simulator replaces its state arrays every step (never writes into them): no copies.
            pos = position_m
            quat = quaternion_xyzw
            gauss, rotate = self._noise.next()
            kept = np.flatnonzero(gauss[:, 6] >= self._drop_threshold)
            if p.position_std_m > 0:
                pos = pos + p.position_std_m * gauss[:, :3]
            if rotate is not None:
                quat = (rotate @ quat[:, :, None])[:, :, 0]
        stamp = step / self.physics_rate_hz
        arrival_step = step + self.latency_steps
        arrival = arrival_step / self.physics_rate_hz
        names = self.names
        # list() of a 2-D array gives its rows as views in one call, cheaper than indexing each.
        rows_p, rows_q = list(pos), list(quat)
        samples = [MocapSample(names[i], stamp, arrival, rows_p[i], rows_q[i]) for i in kept]
        self._queue.append((arrival_step, samples))
