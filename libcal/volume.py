"""The scanner's measurement volume in {S}: a frustum along +z of the scanner frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray, as_batch


@dataclass(frozen=True)
class MeasurementVolume:
    """A rectangular frustum seen from the scanner origin along +z_S.

    The field of view grows linearly from ``fov_near`` at depth ``near`` to ``fov_far`` at
    ``far`` (the seed's Cognex DS1000: 120–175 mm); ``aspect`` is the height/width ratio.
    All in mm, in {S}.
    """

    near: float = 150.0
    far: float = 350.0
    fov_near: float = 120.0
    fov_far: float = 175.0
    aspect: float = 1.0

    def __post_init__(self) -> None:
        if not 0 < self.near < self.far:
            raise ValueError(f"near/far: need 0 < near < far, got {self.near}, {self.far}")
        if self.fov_near <= 0 or self.fov_far <= 0 or self.aspect <= 0:
            raise ValueError("fov_near, fov_far, aspect: must be positive")

    def half_width(self, z: FloatArray | float) -> FloatArray:
        """Half field of view in x (mm) at depth ``z`` (mm)."""
        t = (np.asarray(z) - self.near) / (self.far - self.near)
        return 0.5 * (self.fov_near + t * (self.fov_far - self.fov_near))

    def contains(self, p_S: FloatArray, margin: float = 0.0) -> np.ndarray:
        """Boolean ``(N,)``: points ``(N, 3)`` mm in {S} inside the volume shrunk by ``margin`` mm."""
        p = as_batch(p_S, (3,), "p_S")
        hw = self.half_width(p[:, 2]) - margin
        return (
            (p[:, 2] >= self.near + margin)
            & (p[:, 2] <= self.far - margin)
            & (np.abs(p[:, 0]) <= hw)
            & (np.abs(p[:, 1]) <= hw * self.aspect + margin * (1 - self.aspect))
        )

    def sample(self, n: int, rng: np.random.Generator, margin: float = 0.0) -> FloatArray:
        """``n`` points ``(n, 3)`` mm uniformly inside the volume shrunk by ``margin`` (rejection)."""
        out: list[FloatArray] = []
        hw_max = float(self.half_width(self.far))
        while sum(len(o) for o in out) < n:
            cand = rng.uniform(
                [-hw_max, -hw_max * self.aspect, self.near],
                [hw_max, hw_max * self.aspect, self.far],
                size=(2 * n + 8, 3),
            )
            out.append(cand[self.contains(cand, margin)])
        return np.concatenate(out)[:n]
