"""Rows with any number of typed neighbour slots, grouped by component, and the additive set kernel.

The derivation is in :mod:`.set_regression`: Kff = sum_c A_c K_c(X_c, X_c) A_c^T with X_c the
slots of component c = (receiver type, source type) and A_c (N, P_c) the 0/1 slot-to-row matrix.
"""

from __future__ import annotations

import dataclasses
from typing import Optional, Sequence

import numpy as np
import scipy.sparse

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.gp.kernels import Kernel

ANY_TYPE = "*"
ComponentKey = tuple[str, str]


@dataclasses.dataclass(frozen=True)
class SetData:
    """The neighbour slots of N rows, grouped by component.

    Attributes
    ----------
    keys
        Components (receiver type, source type), sorted.
    x_m
        Per component, (P_c, 3) slot inputs d = p_neighbour - p_self in m, row-major.
    rows
        Per component, (P_c,) index of the row each slot belongs to.
    n_rows
        N.
    """

    keys: tuple[ComponentKey, ...]
    x_m: tuple[np.ndarray, ...]
    rows: tuple[np.ndarray, ...]
    n_rows: int

    def assignment(self, c: int) -> scipy.sparse.csr_matrix:
        """A_c (N, P_c): 1 where slot p belongs to row n."""
        p = self.rows[c].size
        return scipy.sparse.csr_matrix((np.ones(p), (self.rows[c], np.arange(p))), shape=(self.n_rows, p))

    def support(self) -> dict[ComponentKey, tuple[int, int]]:
        """Component -> (rows with at least one slot of it, slots)."""
        return {k: (int(np.unique(r).size), int(r.size)) for k, r in zip(self.keys, self.rows)}


def set_data(d_m: np.ndarray, mask: np.ndarray, receiver_type: Sequence[str], neighbour_type: np.ndarray,
             keys: Optional[Sequence[ComponentKey]] = None) -> SetData:
    """Group the real slots (``mask``) of (N, K, 3) inputs by (receiver, source) type.

    ``receiver_type`` is (N,) (the row's drone) or (N, K) (per slot).

    ``keys`` fixes the component list (slots of other components are an error); by default it
    is every component that has a slot.
    """
    d_m = np.asarray(d_m, dtype=float)
    mask = np.asarray(mask, dtype=bool)
    n = d_m.shape[0]
    if d_m.ndim != 3 or d_m.shape[2] != 3 or mask.shape != d_m.shape[:2]:
        raise DataError(f"set GP inputs: expected d_m (N, K, 3) and mask (N, K), got {d_m.shape} and {mask.shape}")
    recv = np.asarray(receiver_type, dtype=object)
    # One receiver type per row, or per slot (the component a wildcard model resolves a slot to).
    recv = np.repeat(recv.reshape(n, 1), d_m.shape[1], axis=1) if recv.shape == (n,) else recv.reshape(d_m.shape[:2])
    src = np.asarray(neighbour_type, dtype=object).reshape(d_m.shape[:2])
    bad = mask & ~np.all(np.isfinite(d_m), axis=2)
    if bad.any():
        r, j = np.argwhere(bad)[0]
        raise DataError(f"set GP inputs: {int(bad.sum())} neighbour slot(s) with NaN/inf offsets, first row {r} "
                        f"slot {j}: d_m={d_m[r, j]}; a real neighbour needs finite dx, dy, dz")
    rr, jj = np.nonzero(mask)  # row-major: for K = 1 the slots are the rows in order
    slot_keys = [(str(recv[r, j]), str(src[r, j])) for r, j in zip(rr, jj)]
    found = sorted(set(slot_keys))
    if keys is None:
        keys = found
    else:
        keys = [tuple(k) for k in keys]
        extra = [k for k in found if k not in keys]
        if extra:
            raise DataError(f"set GP inputs: component(s) {extra} not among {keys}")
    index = {k: i for i, k in enumerate(keys)}
    which = np.array([index[k] for k in slot_keys], dtype=int)
    xs = tuple(d_m[rr[which == c], jj[which == c]] for c in range(len(keys)))
    rows = tuple(rr[which == c] for c in range(len(keys)))
    return SetData(tuple(keys), xs, rows, n)


def set_gram(kernels: Sequence[Kernel], a: SetData, b: SetData) -> np.ndarray:
    """(N_a, N_b) set-kernel covariance sum_c A_c^a K_c(X_c^a, X_c^b) A_c^b^T of the row sums."""
    out = np.zeros((a.n_rows, b.n_rows))
    for c, k in enumerate(kernels):
        if a.rows[c].size and b.rows[c].size:
            out += a.assignment(c) @ (b.assignment(c) @ k(a.x_m[c], b.x_m[c]).T).T
    return out


def support_blocks(sizes: Sequence[int]) -> list[slice]:
    """Consecutive slices of lengths ``sizes`` (the components' columns in a concatenation)."""
    edges = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    return [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]
