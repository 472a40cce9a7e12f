"""Recorded step inputs of a closed-loop flight: what ``lingp export c --verify`` replays.

A :class:`RecordingController` wraps the Python LinMPC-LinGP controller of one drone in
``run_flight`` and keeps the raw arguments of every step (state, reference, neighbours' predicted
positions, LinGP). They are stored at the horizon flown; a shorter horizon replays the first rows.

``python -m lingp_mpc_ros.onchip.record --gp MODEL.npz --out FILE.npz`` records the swap
(realistic preset, dz 0.3 m, seed 0) and keeps ``verify_steps`` steps (params/onchip.yaml)
around the closest approach, where the half-spaces and the LinGP term are active.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from lingp_mpc_ros.errors import DataError


@dataclasses.dataclass(frozen=True)
class RecordedSteps:
    """Step inputs (S steps, K neighbours, recorded at horizon N_rec).

    Attributes
    ----------
    x
        States (S, 12).
    reference
        References (S, N_rec+1, C), C = 6 | 9 | 12 as the controller got them.
    neighbours_m
        Neighbours' predicted positions (S, K, N_rec+1, 3) (m, world).
    d_mat
        LinGP D per neighbour (S, K, 3, 3) (N/m); zero where no LinGP.
    c_n
        LinGP constant (S, 3) (N).
    has_lingp
        (S,) bool: a LinGP was given at that step.
    """

    x: np.ndarray
    reference: np.ndarray
    neighbours_m: np.ndarray
    d_mat: np.ndarray
    c_n: np.ndarray
    has_lingp: np.ndarray

    @property
    def horizon(self) -> int:
        return self.reference.shape[1] - 1

    def __len__(self) -> int:
        return self.x.shape[0]

    def step_args(self, i: int, horizon: int):
        """(x, reference, neighbour_positions, lingp) of step ``i`` for a controller of ``horizon`` <= N_rec."""
        if horizon > self.horizon:
            raise DataError(f"horizon = {horizon}: the recorded steps have horizon {self.horizon}; expected <= it")
        nb = self.neighbours_m[i, :, : horizon + 1] if self.neighbours_m.shape[1] else None
        lingp = (self.d_mat[i], self.c_n[i]) if self.has_lingp[i] else None
        return self.x[i], self.reference[i, : horizon + 1], nb, lingp

    def save(self, path: str | Path) -> None:
        np.savez_compressed(path, **{f.name: getattr(self, f.name) for f in dataclasses.fields(self)})

    @classmethod
    def load(cls, path: str | Path) -> "RecordedSteps":
        try:
            with np.load(path) as data:
                return cls(**{f.name: np.asarray(data[f.name]) for f in dataclasses.fields(cls)})
        except (OSError, KeyError, ValueError) as exc:
            raise DataError(f"{path}: not a recorded step file ({exc})") from None


class RecordingController:
    """Delegates to ``inner`` and records every step's arguments."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.steps: list[tuple] = []

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def step(self, t_s, x, reference, neighbour_positions=None, lingp=None):
        self.steps.append((np.array(x, float), np.array(reference, float),
                           None if neighbour_positions is None else np.array(neighbour_positions, float),
                           None if lingp is None else (np.array(lingp[0], float), np.array(lingp[1], float))))
        return self.inner.step(t_s, x, reference, neighbour_positions, lingp)

    def recorded(self, start: int = 0, stop: int | None = None) -> RecordedSteps:
        """The steps [start, stop) as arrays (the neighbour count must stay the same)."""
        steps = self.steps[start:stop]
        k = {0 if s[2] is None else (1 if s[2].ndim == 2 else s[2].shape[0]) for s in steps}
        if len(k) != 1:
            raise DataError(f"recorded steps have different neighbour counts {sorted(k)}")
        k_nb = k.pop()
        n1 = steps[0][1].shape[0]
        nb = np.zeros((len(steps), k_nb, n1, 3))
        d_mat = np.zeros((len(steps), k_nb, 3, 3))
        c_n = np.zeros((len(steps), 3))
        has = np.zeros(len(steps), bool)
        for i, (_, _, p, lg) in enumerate(steps):
            if p is not None:
                nb[i] = p.reshape(k_nb, n1, 3)
            if lg is not None:
                has[i] = True
                d_mat[i] = lg[0].reshape(-1, 3, 3)[:k_nb] if k_nb else 0.0
                c_n[i] = lg[1]
        return RecordedSteps(np.stack([s[0] for s in steps]), np.stack([s[1] for s in steps]), nb, d_mat, c_n, has)


def record_swap(gp_path: str | Path, n_steps: int, seed: int = 0, dz_m: float = 0.3) -> RecordedSteps:
    """Fly the swap with LinMPC-LinGP (Python ADMM) and keep ``n_steps`` of the lower drone's steps
    centred on its closest approach to the other drone."""
    from lingp_mpc_ros.control import LinMpcController
    from lingp_mpc_ros.experiments.plans import scenario_plan
    from lingp_mpc_ros.experiments.runner import run_flight
    from lingp_mpc_ros.gp.swarm_model import SwarmForceModel
    from lingp_mpc_ros.planning import load_planner_params
    from lingp_mpc_ros.roles.fly_params import load_fly_params

    fly = load_fly_params()
    plan = scenario_plan("swap", load_planner_params(), dz_m, fly.lower_drone, fly.upper_drone)
    recorders: dict[str, RecordingController] = {}

    def factory(drone, params):
        recorders[drone] = RecordingController(LinMpcController(params))
        return recorders[drone]

    run_flight(plan, "linmpc_lingp", "realistic", seed, gp_model=SwarmForceModel.load(gp_path), fly=fly,
               linmpc_factory=factory)
    rec = recorders[fly.lower_drone]
    gaps = [np.min(np.linalg.norm(s[2].reshape(-1, s[2].shape[-2], 3)[:, 0] - s[0][0:3], axis=1))
            if s[2] is not None else np.inf for s in rec.steps]
    centre = int(np.argmin(gaps))
    start = max(0, min(centre - n_steps // 2, len(rec.steps) - n_steps))
    return rec.recorded(start, start + n_steps)


def main(argv=None) -> int:
    from lingp_mpc_ros.onchip.onchip_params import load_onchip_params

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gp", required=True, metavar="MODEL.npz")
    parser.add_argument("--out", required=True, metavar="FILE.npz")
    args = parser.parse_args(argv)
    steps = record_swap(args.gp, load_onchip_params().verify_steps)
    steps.save(args.out)
    print(f"{args.out}: {len(steps)} steps at horizon {steps.horizon}, "
          f"{int(steps.has_lingp.sum())} with a LinGP")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
