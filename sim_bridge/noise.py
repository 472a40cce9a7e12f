"""Seeded white noise drawn in blocks, so a sample costs an array view instead of a generator call.

Drawing in blocks does not change the statistics or the determinism: the same generator
state gives the same sequence of samples, whatever the block size.
"""

from __future__ import annotations

import numpy as np

from lingp_mpc_ros.rotation import quaternion_multiply, small_rotvec_to_quaternion


class NormalBlocks:
    """Standard normal samples of shape ``shape``, drawn ``block`` at a time from ``rng``.

    Parameters
    ----------
    rng
        The generator (one per noise source).
    shape
        Shape of one sample.
    block
        Samples per generator call.
    rotvec_std_rad, rotvec_columns
        If ``rotvec_std_rad`` > 0, :meth:`next` also returns, for the unit quaternions dq of the
        rotation vectors ``rotvec_std_rad * sample[..., rotvec_columns]``, the matrices L
        (..., 4, 4) of q -> dq * q (Hamilton product), precomputed per block: applying the
        noise to a quaternion is then one matrix product instead of a product of quaternions.
    matrices
        Form those matrices (the numpy path); False keeps only the quaternions dq
        (:attr:`quaternions`), which the compiled kernel applies itself.
    """

    def __init__(self, rng: np.random.Generator, shape: tuple[int, ...], block: int = 256,
                 rotvec_std_rad: float = 0.0, rotvec_columns: slice = slice(0, 3), matrices: bool = True) -> None:
        self._rng = rng
        self._shape = tuple(shape)
        self._block = int(block)
        self._std = float(rotvec_std_rad)
        self._cols = rotvec_columns
        self._matrices = matrices
        self._k = self._block
        #: The current block of samples, (block,) + shape, of their quaternions dq, (block,) + shape[:-1] + (4,),
        #: and of their matrices, (block,) + shape[:-1] + (4, 4); None where not formed.
        self.draws = np.empty((0,) + self._shape)
        self.quaternions = None
        self.rotations = None

    def next(self) -> tuple[np.ndarray, np.ndarray | None]:
        """One sample (view, do not write into it) and its left-multiplication matrices (or None)."""
        k = self.next_row()
        return self.draws[k], (None if self.rotations is None else self.rotations[k])

    def next_row(self) -> int:
        """Advance as :meth:`next` does and return the sample's row in :attr:`draws` and :attr:`rotations`.

        For the compiled simulator kernel, which reads the sample and its quaternion in place (the
        block arrays are replaced, never written into, when a new block is drawn).
        """
        if self._k >= self._block:
            self.draws = self._rng.standard_normal((self._block,) + self._shape)
            if self._std > 0:
                self.quaternions = small_rotvec_to_quaternion(self._std * self.draws[..., self._cols])
            if self._std > 0 and self._matrices:
                # Column c of L is dq * e_c: the Hamilton product written once, in lingp_mpc_ros.rotation.
                self.rotations = np.swapaxes(quaternion_multiply(self.quaternions[..., None, :], np.eye(4)), -1, -2)
            self._k = 0
        k = self._k
        self._k += 1
        return k
