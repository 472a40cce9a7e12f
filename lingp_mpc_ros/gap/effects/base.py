"""A candidate effect: a parametric force model ``f = B(data; shape) @ gains`` and its generic fit.

Each effect states its form through :meth:`CandidateEffect.basis`: for fixed nonlinear
``shape`` parameters the force (N, world) is linear in the ``gains``. Fitting is a grid
over the shapes with linear least squares for the gains, refined by bounded nonlinear least
squares over everything; uncertainties come from the Jacobian with the residual variance
inflated by the residual's autocorrelation (neighbouring rows are not independent).
"""

from __future__ import annotations

import dataclasses
import itertools
from typing import Mapping, Optional, Sequence

import numpy as np
from scipy.fft import next_fast_len
from scipy.optimize import least_squares

from lingp_mpc_ros.gap.dataset import GapData


def autocorrelation_inflation(residual: np.ndarray, segment: np.ndarray, max_lag: int = 60) -> float:
    """Variance inflation 1 + 2 sum rho_k of a residual series (N,) or (N, C), summed until rho turns negative.

    The lagged products are taken only within a run of equal ``segment`` ids (by FFT, per run).
    """
    r = np.asarray(residual, dtype=float)
    if r.ndim == 1:
        r = r[:, None]
    r = r - r.mean(axis=0)
    var = np.sum(r * r)
    n_lag = min(max_lag, r.shape[0] - 1)
    if var <= 0 or r.shape[0] < 3:
        return 1.0
    lagged = np.zeros(n_lag)  # sum over rows and channels of r[t] r[t + k], k = 0 .. n_lag - 1
    for part in np.split(r, np.flatnonzero(np.diff(segment) != 0) + 1):
        m = min(part.shape[0], n_lag)
        if m < 2:
            continue
        nfft = next_fast_len(2 * part.shape[0])
        spectrum = np.fft.rfft(part, nfft, axis=0)
        lagged[:m] += np.fft.irfft(spectrum * np.conj(spectrum), nfft, axis=0)[:m].sum(axis=1)
    total = 1.0
    for rho in lagged[1:] / var:
        if rho <= 0:
            break
        total += 2.0 * float(rho)
    return float(total)


@dataclasses.dataclass(frozen=True)
class FittedEffect:
    """One effect with fitted parameters.

    Attributes
    ----------
    effect
        The candidate it came from.
    shape, gains
        Fitted nonlinear and linear parameters, in the order of the effect's names.
    std
        Standard error of every parameter (shape then gains), autocorrelation-inflated.
    constants
        Data-derived constants fixed at fit time (e.g. a reference voltage), so that the
        fitted model predicts other flights.
    """

    effect: "CandidateEffect"
    shape: tuple
    gains: np.ndarray
    std: np.ndarray
    constants: Mapping[str, float]
    gain_std: Optional[np.ndarray] = None

    @property
    def name(self) -> str:
        return self.effect.name

    def predict(self, data: GapData) -> np.ndarray:
        """(N, 3) force (N, world) of this effect on every row of ``data``."""
        return self.effect.basis(data, self.shape, self.constants) @ self.gains

    def params(self) -> dict[str, float]:
        names = self.effect.shape_names + self.effect.gain_names
        return {n: float(v) for n, v in zip(names, tuple(self.shape) + tuple(self.gains))}

    def params_std(self) -> dict[str, float]:
        names = self.effect.shape_names + self.effect.gain_names
        return {n: float(v) for n, v in zip(names, self.std)}

    def gain_errors(self) -> np.ndarray:
        """(G,) standard errors of the gains: at the fitted shape if known, else the joint fit's."""
        return np.asarray(self.gain_std if self.gain_std is not None else self.std[len(self.shape):], dtype=float)

    def gain_z(self) -> float:
        """Largest |gain| / its standard error at the fitted shape: how far the effect is from absent."""
        g = np.asarray(self.gains, dtype=float)
        s = self.gain_errors()
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.abs(g) / np.where(s > 0, s, np.nan)
        return float(np.nanmax(z)) if np.any(np.isfinite(z)) else 0.0

    def with_gains(self, gains: np.ndarray) -> "FittedEffect":
        return dataclasses.replace(self, gains=np.asarray(gains, dtype=float))


class CandidateEffect:
    """Base class of the library's effects. Subclasses set the names, grid, bounds and :meth:`basis`.

    Attributes
    ----------
    name
        Short identifier used in reports (``"downwash"``, ...).
    summary
        One line: the physical effect and the model's form.
    shape_names, gain_names
        Names (with units) of the nonlinear and linear parameters.
    shape_grid
        Per shape parameter, the grid values tried before the refinement.
    shape_bounds
        Per shape parameter, (low, high) for the refinement.
    gain_bounds
        Per gain, (low, high) where physics fixes a sign or a size (empty: unbounded).
    aliases
        Names of effects that are indistinguishable from this one in the force channel.
    memoryless
        The force of a row depends on that row alone (no filter along the segment): the fit then
        evaluates the basis on the rows it fits only.
    channels
        World axes the force can act on; the basis is zero on the others for every shape.
    """

    name: str = "effect"
    summary: str = ""
    shape_names: tuple = ()
    gain_names: tuple = ()
    shape_grid: tuple = ()
    shape_bounds: tuple = ()
    gain_bounds: tuple = ()
    aliases: tuple = ()
    memoryless: bool = True
    channels: tuple = (0, 1, 2)

    def applicable(self, data: GapData) -> bool:
        """Whether the flight carries what the effect needs (neighbours, voltage, ...)."""
        return True

    def active(self, data: GapData) -> np.ndarray:
        """(N,) rows where the basis can be non-zero for some shape (default: all)."""
        return np.ones(len(data), dtype=bool)

    def constants(self, data: GapData, rows: np.ndarray) -> dict[str, float]:
        """Data-derived constants fixed at fit time (default: none)."""
        return {}

    def basis(self, data: GapData, shape: Sequence[float], constants: Mapping[str, float]) -> np.ndarray:
        """(N, 3, G) force per unit gain (N, world) for the given shape."""
        raise NotImplementedError

    # ------------------------------------------------------------------ fitting
    def fit(self, data: GapData, target_n: np.ndarray, rows: np.ndarray) -> Optional[FittedEffect]:
        """Fit to ``target_n`` (N, 3) on ``rows`` (boolean mask); None if the basis is empty there.

        Only the entries where the basis can be non-zero (:meth:`active` rows, ``channels``) enter the
        least squares: elsewhere the residual is the target whatever the parameters, a constant that
        changes neither the minimiser nor the Jacobian. The residual variance and its autocorrelation
        are taken over every entry of ``rows``.
        """
        rows = np.asarray(rows, dtype=bool)
        if rows.sum() < 10:
            return None
        consts = self.constants(data, rows)
        fit_rows = rows & self.active(data)
        if not fit_rows.any():
            return None
        view = data.take(fit_rows) if self.memoryless else data
        ch = list(self.channels)
        n_gain = len(self.gain_names)

        def basis(shape) -> np.ndarray:
            b = self.basis(view, shape, consts)
            return (b if self.memoryless else b[fit_rows])[:, ch].reshape(-1, n_gain)

        y = target_n[fit_rows][:, ch].reshape(-1)
        best = None
        grid = list(itertools.product(*self.shape_grid)) if self.shape_names else [()]
        for shape in grid:
            x = basis(shape)
            if not np.any(x):
                continue
            gains = self._solve_gains(x, y)
            ss = float(np.sum((y - x @ gains) ** 2))
            if best is None or ss < best[0]:
                best = (ss, shape, gains)
        if best is None:
            return None
        _, shape, gains = best
        n_shape = len(self.shape_names)

        def resid(theta: np.ndarray) -> np.ndarray:
            return basis(theta[:n_shape]) @ theta[n_shape:] - y

        theta0 = np.concatenate([np.asarray(shape, dtype=float), gains])
        if n_shape:
            glo, ghi = self._gain_limits()
            lo = np.concatenate([[b[0] for b in self.shape_bounds], glo])
            hi = np.concatenate([[b[1] for b in self.shape_bounds], ghi])
            theta0 = np.clip(theta0, lo + 1e-12, hi - 1e-12)
            sol = least_squares(resid, theta0, bounds=(lo, hi), x_scale="jac", max_nfev=60)
            theta, jac, r_fit = sol.x, sol.jac, sol.fun
        else:
            theta = theta0
            jac = basis(())
            r_fit = resid(theta)
        # every entry of rows: the target itself where the basis is zero
        r = -target_n[rows]
        sub = fit_rows[rows]
        r_sub = r[sub]
        r_sub[:, ch] = r_fit.reshape(-1, len(ch))
        r[sub] = r_sub
        dof = max(r.size - theta.size, 1)
        sigma2 = float(np.sum(r * r)) / dof
        inflation = autocorrelation_inflation(r, data.segment[rows])
        cov = np.linalg.pinv(jac.T @ jac) * sigma2 * inflation
        std = np.sqrt(np.maximum(np.diag(cov), 0.0))
        # Presence test: the gains' standard errors with the shape held at its fit (the shape-gain
        # trade-off inflates the joint errors without making the effect less present).
        xb = basis(theta[:n_shape])
        gain_std = np.sqrt(np.maximum(np.diag(np.linalg.pinv(xb.T @ xb)) * sigma2 * inflation, 0.0))
        return FittedEffect(self, tuple(float(v) for v in theta[:n_shape]), theta[n_shape:], std, consts,
                            gain_std)

    def _gain_limits(self) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.gain_names)
        if not self.gain_bounds:
            return np.full(n, -np.inf), np.full(n, np.inf)
        return (np.array([b[0] for b in self.gain_bounds], dtype=float),
                np.array([b[1] for b in self.gain_bounds], dtype=float))

    def _solve_gains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        lo, hi = self._gain_limits()
        if np.all(np.isinf(lo)) and np.all(np.isinf(hi)):
            return np.linalg.lstsq(x, y, rcond=None)[0]
        from scipy.optimize import lsq_linear

        # ||x g - y||^2 = ||r g - q^T y||^2 + const for x = q r: the bounded solve on G rows, not N
        q, r = np.linalg.qr(x, mode="reduced")
        return lsq_linear(r, q.T @ y, bounds=(lo, hi)).x


def body_z_force(data: GapData, scalar_n: np.ndarray) -> np.ndarray:
    """(N, 3) force of magnitude ``scalar_n`` (N) along each row's body z axis."""
    return data.body_z * np.asarray(scalar_n)[:, None]
