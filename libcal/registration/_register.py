"""Blade registration: scan in {E} → CAD model in {W}, coarse to fine (seed Section II, eq. 2–3).

Stages: (1) hypotheses — the prior, RANSAC over FPFH feature matches (both also as they are), the
four principal-axes candidates of the whole scan, and when none of these fits, those of the points
inside the CAD's extent at the best so far (the part segmented from its fixture) — each refined by
small_gicp GICP on the coarse voxel grids; the distinct ones within half the best coarse score
then refined on the medium grid, fitted to the CAD faces and **scored after that fit**: the
fraction of a sample of the scan within ``inlier_distance`` of the surface by exact
point-to-surface distance; (2) GICP on the medium grid from the best one's fit; (3) Gauss–Newton
point-to-plane on raw (not voxel-averaged) scan points against the CAD faces' exact closest points
and normals, with Tukey's biweight and a hard trim, each on a denser sample than the last and
each to convergence.
Voxel centroids on the curved leading and trailing edges sit inside the surface, and nearest
*samples* of the model lie on neighbouring facets: either biases a fit by microns, so the last
stage uses neither. A scan is ambiguous only when two fine-fitted hypotheses both fit well (both
at least ``min_fitness``, the second at least ``ambiguity_ratio`` of the best) and place the part
more than ``distinct_mm`` apart (RMS over the model).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
import small_gicp
from scipy.spatial import cKDTree

from libcal._open3d import tensor
from libcal._validation import FloatArray, as_array, as_transform
from libcal.cell import CellModel
from libcal.frames import invert, transform_points, twist_to_transform
from libcal.registration._coarse import (
    feature_candidates,
    principal_axes_candidates,
    segmented_axes_candidates,
    within_extent,
)
from libcal.registration._mapping import scan_to_flange
from libcal.registration._model import RegistrationModel
from libcal.registration._result import RegistrationResult, RegistrationSettings

_LOOSE = {"rotation_epsilon": 1e-4, "translation_epsilon": 1e-2}
_TIGHT = {"rotation_epsilon": 1e-7, "translation_epsilon": 1e-5}


def _nearest(tree: object, points: FloatArray, threads: int) -> FloatArray:
    """Distances (N,) from ``points`` to their nearest neighbour in a small_gicp tree."""
    _, d2 = tree.batch_nearest_neighbor_search(points, num_threads=threads)  # type: ignore[attr-defined]
    return np.sqrt(np.asarray(d2, dtype=np.float64).reshape(-1))


def _gicp(
    target: object,
    tree: object,
    source: object,
    T: FloatArray,
    mcd: float,
    its: int,
    s: RegistrationSettings,
    tol: dict[str, float],
) -> FloatArray:
    r = small_gicp.align(
        target, source, tree, init_T_target_source=T, registration_type="GICP",
        max_correspondence_distance=mcd, num_threads=s.num_threads, max_iterations=its, **tol,
    )  # fmt: skip
    return np.asarray(r.T_target_source)


def _rms_over_model(model: RegistrationModel, T_a: FloatArray, T_b: FloatArray) -> float:
    """RMS distance (mm) between the model's coarse points placed by two ``T_W_E`` candidates."""
    p = np.asarray(model.coarse.points())[:, :3]
    D = invert(T_a) @ T_b
    return float(np.sqrt(np.mean(np.sum((transform_points(D, p) - p) ** 2, axis=1))))


def _motion_metric(model: RegistrationModel) -> FloatArray:
    """The (6, 6) metric M of twists over the model: ``δᵀ M δ`` is the mean squared displacement (mm²)
    of the model's coarse points moved by the twist δ = (translation mm, rotation vector rad) in {W}.

    A point x moves by ``t + ω × x = J(x) δ`` with ``J = [I, -[x]×]``, so M is the mean of ``JᵀJ``:
    ``[[I, -[x̄]×], [[x̄]×, tr(C) I - C]]`` with x̄ the mean and C the mean of ``x xᵀ``.
    """
    x = np.asarray(model.coarse.points())[:, :3]
    m = x.mean(axis=0)
    C = x.T @ x / len(x)
    cross = np.array([[0.0, -m[2], m[1]], [m[2], 0.0, -m[0]], [-m[1], m[0], 0.0]])
    return np.block([[np.eye(3), -cross], [cross, np.trace(C) * np.eye(3) - C]])


def _rms_sigma_over_model(model: RegistrationModel, covariance: FloatArray) -> float:
    """1σ RMS displacement (mm) over the model's coarse points of the twist covariance (6, 6)."""
    return float(np.sqrt(max(np.trace(_motion_metric(model) @ covariance), 0.0)))


def _closest(model: RegistrationModel, x_W: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Distance (N,) to the CAD surface, signed point-to-plane residual (N,) and face normal (N, 3)."""
    q = tensor((x_W - model.centroid).astype(np.float32))
    ans = model.scene.compute_closest_points(q)
    face = ans["primitive_ids"].numpy().astype(np.int64)
    n = model.face_normals[face]
    v0 = model.mesh.vertices[model.mesh.faces[face, 0]]
    dist = np.linalg.norm(x_W - model.centroid - ans["points"].numpy().astype(np.float64), axis=1)
    return dist, np.sum(n * (x_W - v0), axis=1), n


@dataclass(frozen=True, eq=False)
class _Fit:
    """A fine fit: ``T`` (4, 4) T_W_E; ``H`` (6, 6) its normal matrix; ``iterations``; ``r`` the signed
    residuals (mm) and ``d`` the distances to the CAD surface (mm) of the points ``keep`` (N,) marks
    within the trim; ``step`` the RMS displacement over the model (mm) of its last iteration (how
    far from converged it stopped)."""

    T: FloatArray
    H: FloatArray
    iterations: int
    r: FloatArray
    d: FloatArray
    keep: np.ndarray
    step: float


def _fine(
    model: RegistrationModel,
    sample: FloatArray,
    T_W_E: FloatArray,
    s: RegistrationSettings,
    max_iterations: int,
    prior_precision: FloatArray | None = None,
    min_sigma: float = 0.0,
    tolerance: float | None = None,
) -> _Fit:
    """Robust point-to-plane Gauss–Newton from ``T_W_E`` on ``sample`` (N, 3) {E}, mm.

    Iterates until an iteration moves the part by less than ``tolerance`` (mm RMS over the model;
    a quarter of ``max_drift`` by default) or ``max_iterations`` are done. A nearly symmetric part
    (a flat blade along its span) slides there over many iterations, each as long as the last.

    With ``prior_precision`` (6, 6) (mm⁻², rad⁻² on the twist in {W}) the fit is a MAP estimate
    with the start ``T_W_E`` as the prior's mean and the data weighted by the residuals' robust σ;
    the normal matrix returned is then the posterior information (data + prior). ``min_sigma``
    (mm) floors the robust scale: a start millimetres off along a slide (a flat blade along its
    span) is held there by a kernel as narrow as the noise, since the points that would pull it
    on (the end faces) are the ones with the large residuals.
    """
    tol = 0.25 * s.max_drift if tolerance is None else tolerance
    metric = _motion_metric(model)
    T = T_W_E.copy()
    H = np.zeros((6, 6))
    moved = np.zeros(6)  # twist from the start, for the prior's pull
    iterations = 0
    last = float("inf")
    # Clutter far from the part (the fixture, the belt) makes exact closest-point queries slow and
    # can never be within the trim: drop what is outside the CAD's box (grown by the trim and the
    # most a fit moves) first — a test per point, where a k-d tree query costs as much as the fit.
    full = sample
    near_model = within_extent(model, T, sample, s.trim_distance + 2.0 * model.medium_voxel)
    sample = sample[near_model]
    while iterations < max_iterations and len(sample) >= 6:
        iterations += 1
        x = transform_points(T, sample)
        d, r_all, n_all = _closest(model, x)
        keep = d < s.trim_distance
        if keep.sum() < 6:
            break
        xk, n, r, dk = x[keep], n_all[keep], r_all[keep], d[keep]
        # Tukey's biweight on the distance to the surface (a point beyond a face edge is as far as
        # it is, whatever its plane residual), scale from the MAD: clutter close to the part (the
        # fixture's jaws 0.5 mm off the root) gets no pull at all, where a Huber kernel keeps pulling.
        sigma = max(1.4826 * np.median(np.abs(r - np.median(r))), min_sigma) + 1e-9
        w = np.clip(1.0 - (dk / (s.tukey * sigma)) ** 2, 0.0, None) ** 2
        J = np.concatenate([n, np.cross(xk, n)], axis=1)
        Jw = J * w[:, None]
        H = Jw.T @ J
        g = Jw.T @ r
        if prior_precision is None:
            step = -np.linalg.lstsq(H, g, rcond=1e-12)[0]  # a part that slides gives a singular H
        else:
            H = H / sigma**2 + prior_precision
            step = -np.linalg.solve(H, g / sigma**2 + prior_precision @ moved)
        moved += step
        T = twist_to_transform(step) @ T
        last = float(np.sqrt(max(step @ metric @ step, 0.0)))
        if last < tol:
            break
    keep = np.zeros(len(full), dtype=bool)
    r_out, d_out = np.zeros(0), np.zeros(0)
    if len(sample):
        if last >= tol:  # stopped short: the residuals where it stopped
            d, r_all, _ = _closest(model, transform_points(T, sample))
        # else converged: the last iteration's residuals, a move of less than ``tol`` before T
        inside = d < s.trim_distance
        keep[np.flatnonzero(near_model)[inside]] = True
        r_out, d_out = np.asarray(r_all[inside]), np.asarray(d[inside])
    return _Fit(T, H, iterations, r_out, d_out, keep, last)


def _coarse(
    model: RegistrationModel, src_c: object, pts_c: FloatArray, T: FloatArray, s: RegistrationSettings
) -> tuple[FloatArray, float]:
    """A starting ``T_W_E`` refined by GICP on the coarse grids, with a cheap score to rank it by.

    Wide matches onto a fixture can pull a good start (the prior, a feature match) away: the
    caller keeps the start beside its refinement.

    The score (the fraction of the coarse grid's points within 3/4 of a medium voxel of the
    model) only decides which hypotheses are worth a fine fit, never which one wins.
    """
    cv = model.coarse_voxel
    T = _gicp(model.coarse, model.coarse_tree, src_c, T, 5 * cv, 10, s, _LOOSE)
    T = _gicp(model.coarse, model.coarse_tree, src_c, T, 1.5 * cv, 10, s, _LOOSE)
    return T, _near_fraction(model, pts_c, T, s)


def _near_fraction(
    model: RegistrationModel, pts: FloatArray, T: FloatArray, s: RegistrationSettings
) -> float:
    """Fraction of ``pts`` (N, 3) {E} within 3/4 of a medium voxel of the model's grid at ``T_W_E``."""
    near = _nearest(model.medium_tree, transform_points(T, pts), s.num_threads) < 0.75 * model.medium_voxel
    return float(np.mean(near))


def _hypothesis(
    model: RegistrationModel, src_m: object, probe: FloatArray, T: FloatArray, s: RegistrationSettings
) -> tuple[FloatArray, float]:
    """A coarse hypothesis ``T_W_E`` refined (medium GICP, a short fine fit) and its score.

    The score is the fraction of ``probe`` (the scan, strided) within ``inlier_distance`` of the
    CAD surface after the fit, by exact point-to-surface distance.
    """
    mv = model.medium_voxel
    T = _gicp(model.medium, model.medium_tree, src_m, T, 3 * mv, 10, s, _LOOSE)
    T = _gicp(model.medium, model.medium_tree, src_m, T, mv, 10, s, _LOOSE)
    # First with a trim as wide as the coarse grid, so a start a few mm off (a slide along the
    # span) is pulled in; the robust kernel's scale shrinks with the residuals.
    wide = replace(s, trim_distance=max(s.trim_distance, model.coarse_voxel))
    T = _fine(model, probe, T, wide, s.score_iterations).T
    fit = _fine(model, probe, T, s, s.score_iterations)
    return fit.T, float(np.sum(fit.d < s.inlier_distance) / len(probe))


def _contender(
    model: RegistrationModel, probe: FloatArray, T: FloatArray, s: RegistrationSettings
) -> tuple[FloatArray, float]:
    """A runner-up hypothesis fitted to convergence (``max_iterations``, wide trim first), rescored."""
    wide = replace(s, trim_distance=max(s.trim_distance, model.coarse_voxel))
    T = _fine(model, probe, T, wide, s.max_iterations, min_sigma=model.medium_voxel / s.tukey).T
    fit = _fine(model, probe, T, s, s.max_iterations)
    return fit.T, float(np.sum(fit.d < s.inlier_distance) / len(probe))


def _fine_scored(
    model: RegistrationModel,
    src_h: object,
    probe: FloatArray,
    coarse: list[tuple[FloatArray, float]],
    s: RegistrationSettings,
) -> list[tuple[FloatArray, float]]:
    """The distinct coarse hypotheses within half the best coarse score (at most
    ``max_hypotheses``), each fine-fitted and scored by :func:`_hypothesis`."""
    top = max(score for _, score in coarse)
    worth = [h for h in _distinct(model, coarse, s.distinct_mm) if h[1] >= 0.5 * top][: s.max_hypotheses]
    return [_hypothesis(model, src_h, probe, T, s) for T, _ in worth]


def _distinct(
    model: RegistrationModel, fitted: list[tuple[FloatArray, float]], distinct_mm: float
) -> list[tuple[FloatArray, float]]:
    """The fitted hypotheses best first, one per pose (those within ``distinct_mm`` RMS merged)."""
    out: list[tuple[FloatArray, float]] = []
    for T, score in sorted(fitted, key=lambda h: -h[1]):
        if all(_rms_over_model(model, T, T_k) > distinct_mm for T_k, _ in out):
            out.append((T, score))
    return out


def register_points(
    model: RegistrationModel,
    points_E: FloatArray,
    *,
    T_E_W_prior: FloatArray | None = None,
    settings: RegistrationSettings | None = None,
    view_index: np.ndarray | None = None,
) -> RegistrationResult:
    """Register a blade scan already in the flange frame to its CAD model: ``T_E_W``.

    Parameters
    ----------
    model : the CAD model prepared by :func:`prepare_model`.
    points_E : (N, 3) mm, the merged scan in {E} (see :func:`scan_to_flange`), clutter allowed.
    T_E_W_prior : (4, 4) a starting clamping (e.g. the nominal one), or None to search without one.
    settings : :class:`RegistrationSettings` (defaults when None).
    view_index : (N,) int, the view (robot pose) each point came from, for ``view_offsets``.

    Returns
    -------
    RegistrationResult — ``accepted`` False, with the reason in ``message``, when the fit is too
    poor (fitness), covers too little of the model (overlap), or two different alignments fit
    about equally well (ambiguous).
    """
    s = settings if settings is not None else RegistrationSettings()
    P = as_array(points_E, (None, 3), "points_E")
    if len(P) < 100:
        raise ValueError(f"points_E: need at least 100 points, got {len(P)}")
    if view_index is not None and np.shape(view_index) != (len(P),):
        raise ValueError(f"view_index: expected shape ({len(P)},), got {np.shape(view_index)}")
    prior = None if T_E_W_prior is None else as_transform(T_E_W_prior, "T_E_W_prior")
    timings: dict[str, float] = {}
    t0 = time.perf_counter()

    thin = np.ascontiguousarray(P[:: max(1, len(P) // s.coarse_points)])
    src_c, _ = small_gicp.preprocess_points(
        thin, model.coarse_voxel, num_neighbors=10, num_threads=s.num_threads
    )
    probe = P[:: max(1, len(P) // s.score_points)]
    # The hypotheses' medium stage on a lighter grid: the fine fit that follows decides.
    src_h, _ = small_gicp.preprocess_points(
        np.ascontiguousarray(thin[:: max(1, len(thin) // s.score_points)]), model.medium_voxel,
        num_neighbors=10, num_threads=s.num_threads,
    )  # fmt: skip
    pts_c = np.asarray(src_c.points())[:, :3]
    close = [] if prior is None else [invert(prior)]
    if s.feature_iterations > 0:  # RANSAC's draws miss now and then on a cluttered scan: a few runs
        seeds = range(s.seed, s.seed + s.feature_runs)
        close += list(feature_candidates(model, thin, s.feature_iterations, seeds))
    # A start good to a few mm (the prior, a feature match) also goes on as it is.
    coarse = [(T, _near_fraction(model, pts_c, T, s)) for T in close]
    # RANSAC's runs mostly agree: one coarse refinement per distinct start.
    starts = [T for T, _ in _distinct(model, coarse, s.distinct_mm)] if coarse else []
    starts += list(principal_axes_candidates(model, pts_c))
    coarse += [_coarse(model, src_c, pts_c, T, s) for T in starts]
    fitted = _fine_scored(model, src_h, probe, coarse, s)
    best_so_far, best_score = max(fitted, key=lambda h: h[1])
    if best_score < s.min_fitness:
        # Clutter may have swayed the whole scan's axes: the part segmented from its fixture by
        # the CAD's extent at the best so far, and its own axes.
        more = [_coarse(model, src_c, pts_c, T, s)
                for T in segmented_axes_candidates(model, thin, best_so_far, 0.05 * model.size)]  # fmt: skip
        fitted += _fine_scored(model, src_h, probe, more, s) if more else []
    distinct = _distinct(model, fitted, s.distinct_mm)
    best, best_score = distinct[0]
    scores_sorted = np.asarray([score for _, score in distinct])
    timings["coarse"] = time.perf_counter() - t0

    ambiguous = ""
    fitted_out = False
    for T_k, score in distinct[1:]:
        if score >= max(s.ambiguity_ratio * best_score, s.min_fitness):
            # A contender may only be part-way along a slide (a flat blade along its span): fit it
            # out before calling the scan ambiguous.
            T_k, score = _contender(model, probe, T_k, s)
            if score > best_score and not fitted_out:
                # It now fits better than the best: fit that one out as well, then weigh them alike.
                best, best_score = _contender(model, probe, best, s)
                fitted_out = True
            if score > best_score:
                (best, best_score), (T_k, score) = (T_k, score), (best, best_score)
            sep = _rms_over_model(model, best, T_k)
            if sep > s.distinct_mm and score >= max(s.ambiguity_ratio * best_score, s.min_fitness):
                ambiguous = (
                    "ambiguous: two alignments fit about equally after the fine fit (inlier fractions "
                    f"{best_score:.3f} and {score:.3f}) but differ by {sep:.1f} mm RMS over the model"
                )
                break

    # GICP on the medium grid from the best hypothesis's fit: its voxels hold the end faces and the
    # root with full weight, which pins the span of a flat blade that the fine fit's narrow robust
    # kernel would let stall part-way along a slide; the fine fit then slides it the last few
    # hundred µm (voxel centroids sit inside the curved edges) on a light sample first.
    t1 = time.perf_counter()
    T = _gicp(model.medium, model.medium_tree, src_h, best, model.medium_voxel, 20, s, _TIGHT)
    timings["medium"] = time.perf_counter() - t1

    t2 = time.perf_counter()
    # Coarse to fine in density: the many iterations of a slide (a long blade along its span, a
    # start from the medium grid a few hundred µm off) on a light sample, each denser one from the
    # last one's pose, each to convergence. A sample of more points pins the span direction better
    # (taper, twist and the end faces constrain it only weakly), so each moves the part a little on.
    iterations = 0
    for k, n_points in enumerate((s.score_points, s.fine_points, s.final_points)):
        stride = max(1, len(P) // n_points)
        sample = P[::stride]
        floor = model.medium_voxel / s.tukey if k == 0 else 0.0
        fit = _fine(model, sample, T, s, s.max_iterations, min_sigma=floor)
        T, iterations = fit.T, iterations + fit.iterations
        if len(P) < 1.5 * n_points:
            break
    H, r, keep = fit.H, fit.r, fit.keep
    # The last iteration's move: a fit stopped by ``max_iterations`` still on its way along a slide
    # (a nearly symmetric surface, a kernel as narrow as the noise holding back the points that
    # pull) has not found the pose.
    drift = fit.step
    # How far the fine stage took the part from the hypothesis that was scored and weighed against
    # the others: beyond a few inlier bands the pose found is not the one judged (a slide along a
    # flat blade's span that the hypotheses' short fits had not finished, ending anywhere along it).
    unscored = _rms_over_model(model, best, T)
    timings["fine"] = time.perf_counter() - t2

    t3 = time.perf_counter()
    inlier = np.abs(r) < s.inlier_distance
    fitness = float(inlier.sum() / len(sample))
    rmse = float(np.sqrt(np.mean(r[inlier] ** 2))) if inlier.any() else float("inf")
    x_in = transform_points(T, sample[keep][inlier])
    model_pts = np.asarray(model.medium.points())[:, :3]
    covered = (
        np.isfinite(cKDTree(x_in).query(model_pts, distance_upper_bound=model.medium_voxel)[0])
        if len(x_in)
        else np.zeros(1, dtype=bool)
    )
    overlap = float(np.mean(covered))
    dof = max(int(inlier.sum()) - 6, 1)
    sigma2 = float(np.sum(r[inlier] ** 2) / dof) if inlier.any() else float("inf")
    D = np.diag([1.0, 1.0, 1.0, 1.0 / model.size, 1.0 / model.size, 1.0 / model.size])
    eig = np.linalg.eigvalsh(D @ H @ D)  # rotations in mm at the part's size: comparable units
    condition = float(eig[-1] / eig[0]) if eig[0] > 0 else float("inf")
    covariance = sigma2 * np.linalg.pinv(H, rcond=1e-12, hermitian=True)
    uncertainty = _rms_sigma_over_model(model, covariance)
    view_offsets: FloatArray = np.zeros(0)
    if view_index is not None:
        views = np.asarray(view_index)
        view_offsets = _view_offsets(views[::stride][keep], r, int(views.max()) + 1)
    timings["quality"] = time.perf_counter() - t3
    timings["total"] = time.perf_counter() - t0

    problems = []
    if fitness < s.min_fitness:
        problems.append(f"fitness {fitness:.3f} below {s.min_fitness} (wrong part, or the scan misses it)")
    if overlap < s.min_overlap:
        problems.append(f"overlap {overlap:.3f} of the model below {s.min_overlap}")
    if ambiguous:
        problems.append(ambiguous)
    if drift > s.max_drift:
        problems.append(
            f"not converged: the fine fit's last iteration still moved the part by {1e3 * drift:.1f} µm"
            f" RMS over the model (limit {1e3 * s.max_drift:.1f} µm after {s.max_iterations} iterations;"
            " a surface that nearly slides over itself)"
        )
    if unscored > s.max_unscored:
        problems.append(
            f"unjudged: the fine fit moved the part {unscored:.2f} mm RMS over the model from the best"
            f" hypothesis (limit {s.max_unscored:.2f} mm), so the pose found was neither scored nor"
            " weighed against the others (a slide along a surface that nearly slides over itself)"
        )
    if uncertainty > s.max_uncertainty:
        problems.append(
            f"uncertain: the scan pins the part to {1e3 * uncertainty:.0f} µm RMS over the model (1σ,"
            f" limit {1e3 * s.max_uncertainty:.0f} µm; a surface that nearly slides over itself, or noise)"
        )
    if condition > s.max_condition:
        problems.append(
            f"degenerate: the scan hardly constrains the pose (condition number {condition:.3g} > "
            f"{s.max_condition:.3g}; a surface that can slide over itself)"
        )
    message = "; ".join(problems) if problems else (
        f"registered: fitness {fitness:.3f}, inlier RMSE {1e3 * rmse:.1f} µm, overlap {overlap:.3f}"
    )  # fmt: skip
    return RegistrationResult(
        T_E_W=invert(T),
        fitness=fitness,
        inlier_rmse=rmse,
        overlap=overlap,
        covariance=covariance,
        condition_number=condition,
        candidate_scores=scores_sorted,
        n_points=int(keep.sum()),
        iterations=iterations,
        accepted=not problems,
        message=message,
        timings=timings,
        view_offsets=view_offsets,
    )


def _view_offsets(view: np.ndarray, r: FloatArray, n_views: int) -> FloatArray:
    """Median signed point-to-plane residual (mm) of each of ``n_views`` views; NaN where empty."""
    out = np.full(n_views, np.nan)
    for k in np.unique(view):
        out[k] = np.median(r[view == k])
    return out


def register_scan(
    model: RegistrationModel,
    cell: CellModel,
    points_S: FloatArray,
    pose_index: np.ndarray,
    q: FloatArray,
    *,
    T_E_W_prior: FloatArray | None = None,
    settings: RegistrationSettings | None = None,
) -> RegistrationResult:
    """Map a multi-pose scan {S} → {E} with the calibrated ``cell`` and register it (:func:`register_points`).

    ``points_S`` (M, 3) mm, ``pose_index`` (M,) int, ``q`` (K, n) rad as in :func:`scan_to_flange`;
    the mapping's time is reported as ``timings["map"]`` and included in ``timings["total"]``.
    """
    t0 = time.perf_counter()
    P = scan_to_flange(cell, points_S, pose_index, q)
    t_map = time.perf_counter() - t0
    res = register_points(model, P, T_E_W_prior=T_E_W_prior, settings=settings, view_index=pose_index)
    timings = {"map": t_map, **res.timings, "total": res.timings["total"] + t_map}
    return RegistrationResult(**{**res.__dict__, "timings": timings})
