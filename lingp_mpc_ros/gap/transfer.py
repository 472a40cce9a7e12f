"""What of one flight's fit carries over to another flight: the terms the source flight determines.

Within one flight some terms of an effect drift together: the battery voltage falls steadily while
the flight's clock runs (correlation -0.94 on the Neural-Swarm ground walk), so the thrust factor's
voltage and time terms are determined only in their combination along that flight's path, each
alone trading off against the other (there: 3.8 and 2.0 standard errors from zero, against 7.0 for
the constant factor). Held-out blocks of the same flight share that path and cannot show it.
Another flight does not: its voltage follows its own load and charge, its clock starts at another
state of the battery; the combination then predicts a force the flight does not feel.

So a term carries over only if the source flight determines it given its effect's other terms:
``|gain| / s.e. >= min_effect_z`` in the effect's joint fit (the test every selected effect passes
as a whole). Terms that fail are left out together, not one by one: two terms that cannot be told
apart are neither attributable, and re-admitting one after dropping the other would hand it the
other's part. The effect is then refit on the source's training rows without them, in selection
order (each effect on what the carried-over effects before it leave).
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from lingp_mpc_ros.gap.config import GapParams
from lingp_mpc_ros.gap.dataset import GapData
from lingp_mpc_ros.gap.effects import CandidateEffect, FittedEffect


def traded_off_gains(fitted: FittedEffect, data: GapData, min_z: float, max_inflation: float) -> np.ndarray:
    """(G,) True for the gains the source flight determines only in combination with the effect's other gains.

    Such a gain is below ``min_z`` standard errors from zero (the shape held at its fit) and the effect's
    other gains inflate its variance more than ``max_inflation`` times (its variance inflation factor on
    the training rows the effect acts on): it is undetermined because it trades off against them, not
    because it is small. A gain on its own column (a bias's x against its z) is never traded off.
    """
    g = np.abs(np.asarray(fitted.gains, dtype=float))
    s = fitted.gain_errors()
    with np.errstate(divide="ignore", invalid="ignore"):
        undetermined = np.nan_to_num(g / s, nan=0.0) < min_z
    if g.size < 2 or not undetermined.any():
        return np.zeros(g.size, dtype=bool)
    eff = fitted.effect
    rows = data.train & eff.active(data)
    x = eff.basis(data, fitted.shape, fitted.constants)[rows][:, list(eff.channels)].reshape(-1, g.size)
    gram = x.T @ x
    inflation = np.diag(np.linalg.pinv(gram)) * np.diag(gram)
    return undetermined & (inflation > max_inflation)


class _WithoutGains(CandidateEffect):
    """``effect`` with only the gains ``keep`` (the others fixed at zero)."""

    def __init__(self, effect: CandidateEffect, keep: np.ndarray) -> None:
        self.effect, self.keep = effect, np.asarray(keep, dtype=int)
        for name in ("name", "summary", "shape_names", "shape_grid", "shape_bounds", "aliases", "memoryless",
                     "channels"):
            setattr(self, name, getattr(effect, name))
        self.gain_names = tuple(effect.gain_names[i] for i in self.keep)
        self.gain_bounds = tuple(effect.gain_bounds[i] for i in self.keep) if effect.gain_bounds else ()

    def applicable(self, data):
        return self.effect.applicable(data)

    def active(self, data):
        return self.effect.active(data)

    def constants(self, data, rows):
        return self.effect.constants(data, rows)

    def basis(self, data, shape, constants):
        return self.effect.basis(data, shape, constants)[:, :, self.keep]

    def full(self, fit: FittedEffect) -> FittedEffect:
        """``fit`` as a fit of the whole effect: the left-out gains zero, with zero standard error."""
        n_shape, n_gain = len(fit.shape), len(self.effect.gain_names)
        gains, gain_std = np.zeros(n_gain), np.zeros(n_gain)
        gains[self.keep] = fit.gains
        gain_std[self.keep] = fit.gain_errors()
        std = np.concatenate([np.asarray(fit.std[:n_shape], dtype=float), np.zeros(n_gain)])
        std[n_shape + self.keep] = fit.std[n_shape:]
        return FittedEffect(self.effect, fit.shape, gains, std, fit.constants, gain_std)


def transferable(fitted: Sequence[FittedEffect], data: GapData, params: Optional[GapParams] = None,
                 target_n: Optional[np.ndarray] = None) -> list[FittedEffect]:
    """The fitted effects as they carry over to another flight (see the module docstring).

    Parameters
    ----------
    fitted
        Effects selected on ``data`` (in selection order).
    data
        The source flight's rows (its training rows are refit).
    target_n
        (N, 3) force the effects were selected on (default: the nominal residual).
    """
    params = params or GapParams()
    target = data.residual_n if target_n is None else target_n
    out: list[FittedEffect] = []
    running = np.zeros_like(target)
    changed = False
    for f in fitted:
        keep = np.flatnonzero(~traded_off_gains(f, data, params.min_effect_z, params.transfer_max_inflation))
        if keep.size == 0:
            changed = True
            continue
        if keep.size < len(f.gains) or changed:
            # refit: on the source's training rows, of what the carried-over effects before it leave
            reduced = _WithoutGains(f.effect, keep)
            fit = reduced.fit(data, target - running, data.train)
            if fit is None:
                changed = True
                continue
            f = reduced.full(fit)
            changed = True
        out.append(f)
        running = running + f.predict(data)
    return out
