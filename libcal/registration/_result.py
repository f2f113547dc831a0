"""What a blade registration returns."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from libcal._validation import FloatArray


@dataclass(frozen=True)
class RegistrationSettings:
    """Knobs of :func:`register_points`, lengths mm: the one set of defaults the CLI, the API, the
    path transformer on the bus and the gateway's REST jobs all take (each may override a field).

    Attributes
    ----------
    coarse_points : the scan is thinned to about this many points before the coarse voxel grids.
    fine_points : points of the scan (evenly strided, raw, not averaged) used by the fine refinement.
    final_points : points used by its last two iterations (when the scan has that many).
    trim_distance : scan points farther than this from the model after the medium stage are dropped.
    inlier_distance : a scan point within this of the model surface counts as an inlier (for the
        fitness and the hypotheses' scores). 0.3 mm: views mapped with a sphere-based calibration
        and a 0.11 mm-repeatable robot disagree by 0.1–0.4 mm, and a scanner 10× noisier than the
        0.02 mm one still puts most points inside it; wrong blades score 0.04–0.26 at 0.1 mm and
        0.10–0.14 at 0.3 mm, far below ``min_fitness``.
    tukey : Tukey biweight cut-off of the fine stage's robust kernel, in robust σ of the residuals.
    max_iterations : at most, of each of the fine stage's Gauss–Newton fits; each stops sooner once an
        iteration moves the part by less than a quarter of ``max_drift`` (RMS over the model).
    min_fitness : refuse below this inlier fraction of the scan.
    min_overlap : refuse below this fraction of the model's surface covered by the scan.
    ambiguity_ratio : refuse when a second hypothesis, differing by more than ``distinct_mm`` RMS
        over the model, scores after its fine fit at least this fraction of the best and at least
        ``min_fitness`` (both fit well, far apart).
    distinct_mm : see ``ambiguity_ratio``.
    max_hypotheses : at most this many distinct coarse hypotheses (those within half the best
        coarse score) go on to the fine fit and its score.
    score_points : points of the scan (evenly strided) each hypothesis is fitted and scored on.
    score_iterations : Gauss–Newton iterations of that fit.
    feature_iterations : RANSAC iterations over FPFH matches for each feature hypothesis (0: none).
    feature_runs : RANSAC runs, seeded ``seed``, ``seed + 1``, …, each a hypothesis.
    seed : of the RANSAC's generator — a registration is reproducible.
    max_uncertainty : refuse when the covariance leaves the part this uncertain (1σ RMS
        displacement over the model's surface, mm): the pose difference that matters.
    max_drift : refuse when the fine fit's last iteration still moved the part by more than this
        (RMS over the model, mm): a fit stopped on its way along a slide has not found the pose.
    max_unscored : refuse when the fine stage moves the part farther than this (RMS over the model,
        mm) from the best hypothesis: the pose found is then not the one scored and weighed against
        the others (the hypotheses are fitted on ``score_points`` points for ``score_iterations``).
    max_condition : refuse when the fine stage's normal matrix (rotations scaled by the part's size)
        has a larger condition number.
    num_threads : threads small_gicp may use (the reference PC has two cores; 1 is faster when the
        other core is busy).
    """

    coarse_points: int = 50_000
    fine_points: int = 30_000
    final_points: int = 200_000
    trim_distance: float = 3.0
    inlier_distance: float = 0.3
    tukey: float = 4.685
    max_iterations: int = 40
    min_fitness: float = 0.5
    min_overlap: float = 0.2
    ambiguity_ratio: float = 0.8
    distinct_mm: float = 5.0
    max_hypotheses: int = 4
    score_points: int = 5_000
    score_iterations: int = 4
    feature_iterations: int = 10_000
    feature_runs: int = 3
    seed: int = 0
    max_condition: float = 1e6
    max_uncertainty: float = 0.05
    max_drift: float = 0.002
    max_unscored: float = 1.0
    num_threads: int = 2

    def __post_init__(self) -> None:
        if min(self.coarse_points, self.fine_points, self.final_points, self.score_points) < 100:
            raise ValueError(
                "coarse_points, fine_points, final_points, score_points: need ≥ 100, got "
                f"{self.coarse_points}, {self.fine_points}, {self.final_points}, {self.score_points}"
            )
        if (
            min(self.score_iterations, self.max_hypotheses, self.feature_runs) < 1
            or self.feature_iterations < 0
        ):
            raise ValueError(
                "score_iterations, max_hypotheses, feature_runs, feature_iterations: need ≥ 1, ≥ 1, ≥ 1"
                f" and ≥ 0, got {self.score_iterations}, {self.max_hypotheses}, {self.feature_runs},"
                f" {self.feature_iterations}"
            )
        for key in ("trim_distance", "inlier_distance", "tukey", "distinct_mm"):
            if not getattr(self, key) > 0:
                raise ValueError(f"{key}: must be positive, got {getattr(self, key)}")
        if not 0 < self.ambiguity_ratio <= 1:
            raise ValueError(f"ambiguity_ratio: must lie in (0, 1], got {self.ambiguity_ratio}")


@dataclass(frozen=True, eq=False)
class RegistrationResult:
    """The blade's clamping ``T_E_W`` found from a scan, with the figures that say how far to trust it.

    Attributes
    ----------
    T_E_W : (4, 4) the CAD frame {W} in the flange frame {E}, mm.
    fitness : fraction of the scan (fine sample) within ``inlier_distance`` of the model surface.
    inlier_rmse : RMS point-to-surface distance of those inliers, mm.
    overlap : fraction of the model's surface (medium grid) with a scan point within 3 medium voxels / 2.
    covariance : (6, 6) of the twist δ = (translation mm, rotation vector rad) in {W} with
        ``T_W_E_true = twist_to_transform(δ) · T_W_E`` — σ̂² (JᵀWJ)⁻¹ of the point-to-plane fit.
    condition_number : of the fine stage's normal matrix, rotations scaled by the part's size.
    candidate_scores : (C,) inlier fractions after the fine fit of the distinct hypotheses tried
        (one per pose, hypotheses within ``distinct_mm`` merged), best first.
    n_points : scan points used by the fine refinement after trimming.
    iterations : fine-stage Gauss–Newton iterations.
    accepted : False when the result must not be used; ``message`` says why.
    message : what happened, in words.
    timings : seconds per stage (``map``, ``coarse``, ``medium``, ``fine``, ``quality``, ``total``).
    view_offsets : (K,) mm, per view of a multi-pose scan (when the views are known): the median
        signed distance of its points to the registered model along the surface normal (NaN for a
        view with no points near it). Consistent views sit within microns of each other; a view
        tenths of a millimetre off says the calibration is off at that pose.
    """

    T_E_W: FloatArray
    fitness: float
    inlier_rmse: float
    overlap: float
    covariance: FloatArray
    condition_number: float
    candidate_scores: FloatArray
    n_points: int
    iterations: int
    accepted: bool
    message: str
    timings: Mapping[str, float]
    view_offsets: FloatArray = field(default_factory=lambda: np.zeros(0))

    @property
    def view_spread(self) -> float:
        """Largest minus smallest finite :attr:`view_offsets`, mm (0 for fewer than two views)."""
        v = self.view_offsets[np.isfinite(self.view_offsets)]
        return float(v.max() - v.min()) if len(v) > 1 else 0.0
