"""Calibration observations: joint readings and the measured sphere centre in {S} per pose."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray, as_array


@dataclass(frozen=True, eq=False)
class Observations:
    """What a calibration run measured, batch-first.

    Attributes
    ----------
    q : (N, n) joint readings, rad.
    centres_S : (N, 3) measured sphere centres in {S}, mm.
    centre_cov : (N, 3, 3) or None — covariance of each centre, mm²; None = equal, unknown.
    pairs : (M, 2) int or None — index pairs for the pair-differencing methods (paper, [6]);
        None = consecutive observations (0, 1), (2, 3), ….
    """

    q: FloatArray
    centres_S: FloatArray
    centre_cov: FloatArray | None = None
    pairs: np.ndarray | None = None

    def __post_init__(self) -> None:
        q = as_array(self.q, (None, None), "q")
        n_obs = q.shape[0]
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "centres_S", as_array(self.centres_S, (n_obs, 3), "centres_S"))
        if self.centre_cov is not None:
            cov = as_array(self.centre_cov, (n_obs, 3, 3), "centre_cov")
            if np.any(np.linalg.eigvalsh(0.5 * (cov + np.swapaxes(cov, 1, 2)))[:, 0] <= 0):
                raise ValueError("centre_cov: every covariance must be positive definite")
            object.__setattr__(self, "centre_cov", cov)
        if self.pairs is not None:
            pairs = np.asarray(self.pairs)
            if pairs.ndim != 2 or pairs.shape[1] != 2 or not np.issubdtype(pairs.dtype, np.integer):
                raise ValueError(f"pairs: expected integer shape (M, 2), got {pairs.shape}")
            if pairs.size and (pairs.min() < 0 or pairs.max() >= n_obs):
                raise ValueError(f"pairs: indices must lie in [0, {n_obs - 1}]")
            object.__setattr__(self, "pairs", pairs)

    @property
    def n(self) -> int:
        """Number of observations N."""
        return int(self.q.shape[0])

    def pair_indices(self) -> np.ndarray:
        """The index pairs ``(M, 2)``: the given ones, or consecutive observations."""
        if self.pairs is not None:
            return self.pairs
        m = self.n // 2
        return np.arange(2 * m).reshape(m, 2)

    def subset(self, index: np.ndarray) -> Observations:
        """The observations at ``index`` (pairs dropped: they refer to the full set)."""
        cov = None if self.centre_cov is None else self.centre_cov[index]
        return Observations(self.q[index], self.centres_S[index], cov)
