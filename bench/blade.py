"""Blade benchmark (issue 5): registration accuracy, success rate, 1M-point timing against Open3D's
pipelines, end-to-end path accuracy with three calibrations, and path inverse-kinematics speed.

Run: ``python bench/blade.py [--trials 100] [--accuracy-trials 5] [--path-seeds 5] [--check-views 3]
[--only path,ik]``.

Set-up: the seed's cell (IRB6650S with Table II errors, the IV-A scanner pose), the 900 mm nuclear
blade clamped 60 mm out on the flange with a random error (±3 mm per axis, up to 3°), four views
(two per side, pitched 30° so that the tip cap and the root block's top face show) ray cast by an
area scanner at the origin of {S} (σ_z = 0.02 mm along the ray, incidence ≤ 75°), the clamping
fixture in view as clutter, 0.1 % stray points. "RMS over the blade" is the RMS distance between
the registered and the true placement of 20k points spread uniformly over the blade's surface.
Timings are wall clock on whatever else the machine is running; the registration model of the CAD
mesh is built once per blade (its time is printed, not counted). The path rows add, for the
identified calibration, check views (``libcal.path.plan_check_views``): ``--check-views`` scans per
raster strip at the waypoints' postures backed 50 mm off the belt, with the belt over its wheel in
view as clutter; each refines the clamping (``libcal.registration.register_locally``, the prior's σ
from the merged views' spread) and the waypoints use it interpolated along their strip.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import open3d as o3d
import small_gicp

from libcal import CellModel, MeasurementVolume
from libcal.blade import NUCLEAR_SPEC, Blade, nuclear_blade, raster_path, sample_surface
from libcal.frames import invert, transform_points
from libcal.identification import Observations, calibrate_identified, calibrate_paper, linear_initial_model
from libcal.kinematics import forward_kinematics
from libcal.noise import repeatability_sigma
from libcal.path import (
    T_T_P_CONTACT,
    blade_scan_poses,
    default_belt_frame,
    nominal_blade_clamping,
    plan_check_views,
    plan_joint_path,
    tool_in_base,
    waypoint_clampings,
)
from libcal.planning import physical_poses, plan_poses
from libcal.registration import (
    RegistrationModel,
    RegistrationSettings,
    local_prior_sigma,
    prepare_model,
    register_locally,
    register_points,
    register_scan,
    scan_to_flange,
)
from libcal.simulation import (
    BladeScan,
    BladeScanner,
    belt_occluder,
    clamp_fixture,
    measure_centres,
    paper_cell,
    random_clamping,
    scan_blade,
)

CENTRE_SIGMA = 0.015
REPEATABILITY = 0.11
SIGMA_CENTRE_TOTAL = float(np.hypot(CENTRE_SIGMA, repeatability_sigma(REPEATABILITY)))
BIG = BladeScanner(n_x=1080, n_y=640)  # ≈ 1.0M points over the four views
SMALL = BladeScanner()  # ≈ 140k points
BIG_POINTS = 1_000_000


def surface_rms(surface: np.ndarray, T_a: np.ndarray, T_b: np.ndarray) -> float:
    d = transform_points(T_a, surface) - transform_points(T_b, surface)
    return float(np.sqrt(np.mean(np.sum(d**2, axis=1))))


def simulate(true: CellModel, blade: Blade, q: np.ndarray, rng: np.random.Generator, scanner: BladeScanner):
    T_true = random_clamping(nominal_blade_clamping(), rng)
    scan = scan_blade(true, q, blade.mesh, T_true, rng, scanner=scanner, fixture_E=clamp_fixture(blade.spec))
    return T_true, scan


def accuracy(true, blade, model, q, surface, n: int) -> None:
    print(f"== Registration accuracy: 1M-point scans, noise-free calibration, σ_z 0.02 mm, {n} clampings ==")
    rng = np.random.default_rng(100)
    errs, sig = [], []
    for _ in range(n):
        T_true, scan = simulate(true, blade, q, rng, BIG)
        res = register_scan(model, true, scan.points_S, scan.pose_index, scan.q)
        errs.append(surface_rms(surface, res.T_E_W, T_true))
        sig.append(np.sqrt(np.diag(res.covariance)))
    e = np.array(errs) * 1e3
    print(f"  RMS over the blade: mean {e.mean():.2f} µm, max {e.max():.2f} µm   (goal ≤ 2 µm)")
    s = np.mean(sig, axis=0)
    print(
        f"  reported 1σ: translation ({1e3 * s[0]:.2f}, {1e3 * s[1]:.2f}, {1e3 * s[2]:.2f}) µm,"
        f" rotation ({1e6 * s[3]:.2f}, {1e6 * s[4]:.2f}, {1e6 * s[5]:.2f}) µrad; the span (z_W) is weakest\n"
    )


def success(true, blade, model, q, surface, n: int) -> None:
    print(f"== Success without a prior: {n} random clampings, ~140k-point scans, inside 0.05 mm ==")
    rng = np.random.default_rng(200)
    ok, refused, worst, times = 0, 0, 0.0, []
    for _ in range(n):
        T_true, scan = simulate(true, blade, q, rng, SMALL)
        res = register_scan(model, true, scan.points_S, scan.pose_index, scan.q)
        e = surface_rms(surface, res.T_E_W, T_true)
        ok += int(res.accepted and e < 0.05)
        refused += int(not res.accepted)
        worst = max(worst, e)
        times.append(res.timings["total"])
    print(
        f"  success {ok}/{n} (goal ≥ 99/100), refused {refused}, worst RMS {1e3 * worst:.2f} µm,"
        f" median time {np.median(times):.2f} s\n"
    )


def o3d_cloud(points: np.ndarray, voxel: float, normals: bool) -> o3d.geometry.PointCloud:
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    pc = pc.voxel_down_sample(voxel)
    if normals:
        pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=3 * voxel, max_nn=30))
    return pc


def peers(true, blade, model: RegistrationModel, q, surface) -> None:
    print("== 1M-point scan end to end (map {S}→{E}, coarse with no prior, fine) — same data for all ==")
    rng = np.random.default_rng(300)
    T_true, scan = simulate(true, blade, q, rng, BIG)
    print(f"  scan: {len(scan.points_S)} points, {len(scan.q)} poses")
    res = register_scan(model, true, scan.points_S, scan.pose_index, scan.q)
    t = res.timings
    print(
        f"  ours (principal axes + small_gicp GICP coarse/medium + exact point-to-CAD Tukey GN): "
        f"{t['total']:.2f} s, RMS {1e3 * surface_rms(surface, res.T_E_W, T_true):.2f} µm  (goal ≤ 1.0 s)"
    )
    print("    stages: " + ", ".join(f"{k} {v:.3f} s" for k, v in t.items() if k != "total"))

    target_pts = model.points
    t0 = time.perf_counter()
    P = scan_to_flange(true, scan.points_S, scan.pose_index, scan.q)
    t_map = time.perf_counter() - t0
    tgt5 = o3d_cloud(target_pts, 5.0, True)
    tgt_fine = o3d_cloud(target_pts, 0.5, True)
    fp = o3d.pipelines.registration.compute_fpfh_feature(
        tgt5, o3d.geometry.KDTreeSearchParamHybrid(radius=25.0, max_nn=100)
    )
    t0 = time.perf_counter()
    src5 = o3d_cloud(P, 5.0, True)
    fs = o3d.pipelines.registration.compute_fpfh_feature(
        src5, o3d.geometry.KDTreeSearchParamHybrid(radius=25.0, max_nn=100)
    )
    reg = o3d.pipelines.registration
    ransac = reg.registration_ransac_based_on_feature_matching(
        src5, tgt5, fs, fp, True, 7.5, reg.TransformationEstimationPointToPoint(False), 3,
        [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(7.5)],
        reg.RANSACConvergenceCriteria(100000, 0.999),
    )  # fmt: skip
    t_coarse = time.perf_counter() - t0
    coarse_err = surface_rms(surface, invert(ransac.transformation), T_true)
    t0 = time.perf_counter()
    src_fine = o3d_cloud(P, 0.5, True)
    t_fine_pre = time.perf_counter() - t0
    crit = reg.ICPConvergenceCriteria(relative_fitness=1e-9, relative_rmse=1e-9, max_iteration=30)
    t0 = time.perf_counter()
    T = ransac.transformation
    for mcd in (3.0, 1.0, 0.3):
        T = reg.registration_icp(
            src_fine, tgt_fine, mcd, T, reg.TransformationEstimationPointToPlane(reg.TukeyLoss(k=0.1)), crit
        ).transformation
    t_p2l = time.perf_counter() - t0
    print(
        f"  Open3D standard (FPFH + RANSAC + point-to-plane ICP, Tukey, 0.5 mm voxels): "
        f"{t_map + t_coarse + t_fine_pre + t_p2l:.2f} s (RANSAC {t_coarse:.2f} s, {1e3 * coarse_err:.0f} µm;"
        f" ICP {t_p2l:.2f} s), RMS {1e3 * surface_rms(surface, invert(T), T_true):.2f} µm"
    )
    t0 = time.perf_counter()
    T = ransac.transformation
    for mcd in (3.0, 1.0, 0.3):
        T = reg.registration_generalized_icp(
            src_fine, tgt_fine, mcd, T, reg.TransformationEstimationForGeneralizedICP(), crit
        ).transformation
    t_gicp = time.perf_counter() - t0
    print(
        f"  Open3D GICP from the same RANSAC start (0.5 mm voxels): "
        f"{t_map + t_coarse + t_fine_pre + t_gicp:.2f} s (GICP {t_gicp:.2f} s),"
        f" RMS {1e3 * surface_rms(surface, invert(T), T_true):.2f} µm"
    )
    # small_gicp alone, from a start as good as our medium stage's (the true pose moved 0.35 mm).
    t0 = time.perf_counter()
    src_sg, _ = small_gicp.preprocess_points(P, 1.0, num_neighbors=10)
    tgt_sg, tree_sg = small_gicp.preprocess_points(target_pts, 1.0, num_neighbors=10)
    t_pre_sg = time.perf_counter() - t0
    T0 = invert(T_true)
    T0[:3, 3] += 0.2
    t0 = time.perf_counter()
    r = small_gicp.align(tgt_sg, src_sg, tree_sg, init_T_target_source=T0, registration_type="GICP",
                         max_correspondence_distance=1.0, max_iterations=30,
                         rotation_epsilon=1e-7, translation_epsilon=1e-5)  # fmt: skip
    print(
        f"  small_gicp GICP alone (1 mm voxels, start 0.35 mm off): {time.perf_counter() - t0:.2f} s"
        f" (+ {t_pre_sg:.2f} s voxels/covariances), RMS "
        f"{1e3 * surface_rms(surface, invert(r.T_target_source), T_true):.2f} µm"
        " (slow: the fixture's clutter far from the model makes its nearest-neighbour search expensive)\n"
    )


def _peer_fpfh_ransac(P: np.ndarray, target: np.ndarray, size: float):
    """Open3D FPFH + RANSAC at the feature grid (diagonal / 50): T_target_source, seconds."""
    reg = o3d.pipelines.registration
    v = size / 50.0
    t0 = time.perf_counter()
    tgt, src = o3d_cloud(target, v, True), o3d_cloud(P, v, True)
    param = o3d.geometry.KDTreeSearchParamHybrid(radius=5 * v, max_nn=100)
    ft, fs = reg.compute_fpfh_feature(tgt, param), reg.compute_fpfh_feature(src, param)
    r = reg.registration_ransac_based_on_feature_matching(
        src, tgt, fs, ft, True, 1.5 * v, reg.TransformationEstimationPointToPoint(False), 3,
        [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(1.5 * v)],
        reg.RANSACConvergenceCriteria(100000, 0.999),
    )  # fmt: skip
    return np.asarray(r.transformation), time.perf_counter() - t0


def _peer_icp(P: np.ndarray, target: np.ndarray, T: np.ndarray, voxel: float):
    """Open3D point-to-plane ICP (Tukey) from ``T``: T_target_source, fitness at 0.3 mm, seconds."""
    reg = o3d.pipelines.registration
    t0 = time.perf_counter()
    src, tgt = o3d_cloud(P, voxel, True), o3d_cloud(target, voxel, True)
    crit = reg.ICPConvergenceCriteria(relative_fitness=1e-9, relative_rmse=1e-9, max_iteration=30)
    for mcd in (6 * voxel, 2 * voxel, 0.3):
        r = reg.registration_icp(
            src, tgt, mcd, T, reg.TransformationEstimationPointToPlane(reg.TukeyLoss(k=0.1)), crit
        )
        T = r.transformation
    return np.asarray(T), float(r.fitness), time.perf_counter() - t0


def _peer_small_gicp(P: np.ndarray, target: np.ndarray, T: np.ndarray, voxel: float):
    """small_gicp GICP from ``T``: T_target_source, fitness (inlier fraction), seconds."""
    t0 = time.perf_counter()
    src, _ = small_gicp.preprocess_points(P, voxel, num_neighbors=10)
    tgt, tree = small_gicp.preprocess_points(target, voxel, num_neighbors=10)
    for mcd in (6 * voxel, 2 * voxel, voxel):
        r = small_gicp.align(tgt, src, tree, init_T_target_source=T, registration_type="GICP",
                             max_correspondence_distance=mcd, max_iterations=30,
                             rotation_epsilon=1e-7, translation_epsilon=1e-5)  # fmt: skip
        T = r.T_target_source
    return np.asarray(T), float(r.num_inliers / max(src.size(), 1)), time.perf_counter() - t0


#: The peers' fine stages and their voxel, mm, after the same FPFH + RANSAC start.
PEERS = (("Open3D FPFH+RANSAC+ICP", _peer_icp, 0.5), ("FPFH+small_gicp", _peer_small_gicp, 1.0))


def corpus(seeds: int, n_points: int, big: int) -> None:
    """The generalisation table over the independent corpus (tests/independent/blade_corpus.py)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "independent"))
    import blade_corpus as bc

    variants = (
        ("plate+jaw 18 %", bc.ScanCase(n_points)),
        ("chuck 18 %, prior", bc.ScanCase(n_points, fixture="chuck")),
        ("V-block 30 %", bc.ScanCase(n_points, fixture="vblock", clutter=0.30)),
        ("views 0,1,2", bc.ScanCase(n_points, views=(0, 1, 2))),
        ("views 0,3", bc.ScanCase(n_points, views=(0, 3))),
        ("10× noise", bc.ScanCase(n_points, sigma=0.2)),
    )
    print(
        f"== Generalisation over the independent corpus: {len(bc.BLADES)} blades × {len(variants)} scans ×"
        f" {seeds} seeds at {n_points // 1000}k points, clamped 10–20° and 15–30 mm off nominal ==\n"
        "  blades: " + ", ".join(b.name for b in bc.BLADES) + "; 0.1 % strays; good = within 0.05 mm RMS;"
        " wrong part: each blade's scan against the next blade's model"
    )
    rows = {k: {"good": 0, "acc": 0, "worst": 0.0, "wrong_pose": 0, "refused": 0, "n_wrong": 0, "t": []}
            for k in ("grindcell", "Open3D FPFH+RANSAC+ICP", "FPFH+small_gicp")}  # fmt: skip
    settings = RegistrationSettings()
    built = {}
    for case in bc.BLADES:
        mesh = bc.blade_mesh(case)
        spacing = max(0.7, float(np.linalg.norm(mesh.extent)) / 800)
        built[case.name] = (case, mesh, prepare_model(mesh, np.random.default_rng(0), spacing=spacing),
                            bc.surface_points(mesh, 5000, np.random.default_rng(1)))  # fmt: skip
    names = list(built)
    for b, name in enumerate(names):
        case, mesh, model, surf = built[name]
        size = float(np.linalg.norm(mesh.extent))
        for v, (label, sc) in enumerate(variants):
            for seed in range(seeds):
                rng = np.random.default_rng(1000 * b + 10 * v + seed)
                s = bc.scan(mesh, case, sc, rng)
                prior = s.T_E_W_nominal if "prior" in label else None
                res = register_points(model, s.points_E, T_E_W_prior=prior, settings=settings)
                e = bc.rms_over_part(surf, res.T_E_W, s.T_E_W)
                r = rows["grindcell"]
                r["good"] += 1
                r["t"].append(res.timings["total"])
                if res.accepted:
                    r["acc"] += int(e < 0.05)
                    r["wrong_pose"] += int(e >= 0.05)
                    r["worst"] = max(r["worst"], e if e < 0.05 else r["worst"])
                    if e >= 0.05:
                        print(f"  grindcell accepted a wrong pose: {name} {label} seed {seed}, {e:.3f} mm")
                else:
                    print(f"  grindcell refused {name} {label} seed {seed} ({1e3 * e:.1f} µm): {res.message}")
                T0, t_r = _peer_fpfh_ransac(s.points_E, model.points, size)
                for key, fine, voxel in PEERS:
                    T, fit, t_f = fine(s.points_E, model.points, T0, voxel)
                    ep = bc.rms_over_part(surf, invert(T), s.T_E_W)
                    r = rows[key]
                    r["good"] += 1
                    r["t"].append(t_r + t_f)
                    ok = fit >= settings.min_fitness  # a peer "accepts" by its own fitness
                    r["acc"] += int(ok and ep < 0.05)
                    r["wrong_pose"] += int(ok and ep >= 0.05)
                    r["worst"] = max(r["worst"], ep if ok and ep < 0.05 else r["worst"])
        # the wrong part: this blade's scan against the next blade's model
        other = built[names[(b + 1) % len(names)]][2]
        s = bc.scan(mesh, case, bc.ScanCase(n_points), np.random.default_rng(5000 + b))
        res = register_points(other, s.points_E, settings=settings)
        rows["grindcell"]["n_wrong"] += 1
        rows["grindcell"]["refused"] += int(not res.accepted)
        T0, _ = _peer_fpfh_ransac(s.points_E, other.points, float(np.linalg.norm(other.mesh.extent)))
        for key, fine, voxel in PEERS:
            _, fit, _ = fine(s.points_E, other.points, T0, voxel)
            rows[key]["n_wrong"] += 1
            rows[key]["refused"] += int(fit < settings.min_fitness)
    print(
        f"  {'method':24s} {'good scans accepted':>20s} {'worst accepted':>15s} {'wrong poses':>12s}"
        f" {'wrong parts':>12s} {'median time':>12s}\n"
        f"  {'':24s} {'(goal ≥ 99 %)':>20s} {'(≤ 2 µm)':>15s} {'accepted (0)':>12s}"
        f" {'refused 100%':>12s} {'':>12s}"
    )
    for key, r in rows.items():
        print(
            f"  {key:24s} {r['acc']:>9d}/{r['good']} {100 * r['acc'] / r['good']:5.1f} %"
            f" {1e3 * r['worst']:>12.2f} µm {r['wrong_pose']:>12d} {r['refused']:>6d}/{r['n_wrong']}"
            f" {np.median(r['t']):>10.2f} s"
        )
    print("  (peers accept by their own fitness ≥ min_fitness; they have no ambiguity or overlap check)")
    # 1M points in-process, one case, all three
    case, mesh, model, surf = built["compressor-600"]
    s = bc.scan(mesh, case, bc.ScanCase(big), np.random.default_rng(7))
    res = register_points(model, s.points_E, settings=settings)
    T0, t_r = _peer_fpfh_ransac(s.points_E, model.points, float(np.linalg.norm(mesh.extent)))
    T1, _, t1 = _peer_icp(s.points_E, model.points, T0, 0.5)
    T2, _, t2 = _peer_small_gicp(s.points_E, model.points, T0, 1.0)
    print(
        f"  {len(s.points_E)} points (compressor-600, plate+jaw), in-process: grindcell"
        f" {res.timings['total']:.2f} s ({1e3 * bc.rms_over_part(surf, res.T_E_W, s.T_E_W):.2f} µm,"
        f" {'accepted' if res.accepted else 'refused'}; goal ≤ 1.5 s); Open3D FPFH+RANSAC+ICP"
        f" {t_r + t1:.2f} s ({1e3 * bc.rms_over_part(surf, invert(T1), s.T_E_W):.2f} µm);"
        f" FPFH+small_gicp {t_r + t2:.2f} s ({1e3 * bc.rms_over_part(surf, invert(T2), s.T_E_W):.2f} µm)\n"
        "    grindcell stages: "
        + ", ".join(f"{k} {v:.3f} s" for k, v in res.timings.items() if k != "total")
        + "\n"
    )


def job_workspace(
    nominal: CellModel, blade: Blade, q_scan: np.ndarray, path
) -> tuple[np.ndarray, np.ndarray]:
    """Where the job needs accuracy: the scan poses (mid-span point), every 20th path pose (contact)."""
    T0 = nominal_blade_clamping()
    plan = plan_joint_path(nominal.robot, path, T0, tool_in_base(default_belt_frame(), nominal))
    mid = transform_points(T0, np.array([0.0, 0.0, blade.spec.root_height + 0.5 * blade.spec.span]))
    q = np.concatenate([q_scan, plan.q[::20]])
    p = np.concatenate(
        [np.broadcast_to(mid, (len(q_scan), 3)), transform_points(T0, path.T_W_P[::20, :3, 3])]
    )
    return q, p


def calibrations(
    true: CellModel, nominal: CellModel, q_cal: np.ndarray, rng, sigma: float, rp: float
) -> dict[str, CellModel]:
    c = measure_centres(true, q_cal, rng, centre_sigma=sigma, repeatability=rp)
    obs = Observations(q_cal, c)
    return {
        "identified": calibrate_identified(obs, nominal).model,
        "paper": calibrate_paper(obs, nominal).model,
        "nominal": linear_initial_model(nominal, obs),
    }


def _true_contacts(true, model, path, T_E_W, T_true, T_T_S, rng, repeatability: float):
    """Plan on ``model`` for the clamping(s) ``T_E_W``, run on the true robot: contact points in {T}."""
    plan = plan_joint_path(
        model.robot, path, T_E_W, tool_in_base(T_T_S, model), nominal=paper_cell()[1].robot
    )
    T_B_E = forward_kinematics(true.robot, plan.q)
    if repeatability > 0:
        T_B_E[:, :3, 3] += rng.normal(0.0, repeatability_sigma(repeatability), (len(T_B_E), 3))
    T_T_P = T_T_S @ true.T_S_B @ T_B_E @ T_true @ path.T_W_P
    return np.asarray(T_T_P[:, :3, 3] - T_T_P_CONTACT[:3, 3]), plan.feasible


def contact_errors(
    true, model, blade, model_reg, q_scan, path, rng, repeatability: float, per_strip: int = 0
) -> dict[str, tuple[np.ndarray, bool]]:
    """True contact points in {T} (intended: the origin) and whether registration and path were
    accepted: ``merged`` with the one merged registration; with ``per_strip`` > 0 also ``checked``,
    with that many check views per strip (belt in view, ``CHECK_TIMES`` collects their time)."""
    T_true = random_clamping(nominal_blade_clamping(), rng)
    fixture = clamp_fixture(blade.spec)
    scan: BladeScan = scan_blade(
        true, q_scan, blade.mesh, T_true, rng, scanner=SMALL, fixture_E=fixture, repeatability=repeatability
    )
    res = register_scan(model_reg, model, scan.points_S, scan.pose_index, scan.q)
    T_T_S = default_belt_frame()  # the belt is fixed in the world frame {S}
    e, feasible = _true_contacts(true, model, path, res.T_E_W, T_true, T_T_S, rng, repeatability)
    out = {"merged": (e, res.accepted and feasible)}
    if per_strip and res.accepted:
        views = plan_check_views(
            model.robot, path, res.T_E_W, tool_in_base(T_T_S, model), per_strip=per_strip,
            nominal=paper_cell()[1].robot,
        )  # fmt: skip
        check = scan_blade(
            true, views.q, blade.mesh, T_true, rng, scanner=SMALL, fixture_E=fixture,
            repeatability=repeatability, occluders_S=belt_occluder(T_T_S),
        )  # fmt: skip
        t0 = time.perf_counter()
        local = register_locally(
            model_reg, model, check.points_S, check.pose_index, check.q, res.T_E_W,
            prior_sigma=local_prior_sigma(res.view_spread),
        )  # fmt: skip
        clampings = waypoint_clampings(path, views, local.T_E_W, local.accepted)
        CHECK_TIMES.append((len(views), int(local.accepted.sum()), time.perf_counter() - t0))
        e, feasible = _true_contacts(true, model, path, clampings, T_true, T_T_S, rng, repeatability)
        out["checked"] = (e, feasible)
    return out


#: (views, accepted, seconds of refinement and interpolation) per job with check views.
CHECK_TIMES: list[tuple[int, int, float]] = []


def _rms_row(label: str, errs: list[np.ndarray], note: str = "") -> str:
    e = np.concatenate(errs)
    d = np.linalg.norm(e, axis=1)
    return (
        f"  {label:24s} 3-D RMS {np.sqrt(np.mean(d**2)):.4f} mm, max {d.max():.4f} mm;"
        f" along the belt normal RMS {np.sqrt(np.mean(e[:, 2] ** 2)):.4f} mm   {note}"
    )


#: (calibration data, centre σ mm, robot RP mm, poses, design) of the path-accuracy rows.
PATH_CONDITIONS = (
    ("ideal data (Table III set-up)", 0.0, 0.0, 80, "planned"),
    ("scanner noise only", CENTRE_SIGMA, 0.0, 80, "planned"),
    ("scanner noise + robot RP", CENTRE_SIGMA, REPEATABILITY, 80, "physical"),
    ("scanner noise + robot RP", CENTRE_SIGMA, REPEATABILITY, 80, "planned"),
    ("scanner noise + robot RP", CENTRE_SIGMA, REPEATABILITY, 450, "planned"),
)


def path_accuracy(true, nominal, blade, model_reg, q_scan, seeds: int, per_strip: int) -> None:
    path = raster_path(NUCLEAR_SPEC, strips_per_side=8, spacing=10.0)
    print(
        "== Path accuracy end to end: calibrate → scan → register → IK → run on the true robot;"
        f" {len(path)} waypoints, {seeds} seeds per row ==\n"
        "  calibration poses: physical (random, sphere in the volume) or planned for this job (I-optimal"
        " for the scan poses and the path's contact points); the three methods on the same data;\n"
        "  + check views: the identified calibration with the clamping refined at"
        f" {per_strip} scans per strip next to the belt (50 mm off it, belt in view),"
        " interpolated per waypoint"
    )
    q_work, p_work = job_workspace(nominal, blade, q_scan, path)
    goals = {
        "identified": "goal ≤ 0.05 mm RMS",
        "identified + check views": "goal ≤ 0.05 mm RMS (a refused registration plans no path)",
        "paper": "",
        "nominal": "expect > 1 mm",
    }
    CHECK_TIMES.clear()
    for label, sigma, rp, n_poses, design in PATH_CONDITIONS:
        rows: dict[str, list[np.ndarray]] = {name: [] for name in goals}
        accepted = dict.fromkeys(rows, 0)
        predicted = []
        for seed in range(seeds):
            rng = np.random.default_rng(400 + seed)
            if design == "planned":
                total = (
                    float(np.hypot(sigma, repeatability_sigma(rp))) or 0.01
                )  # any scale: the plan is the same
                plan = plan_poses(nominal, MeasurementVolume(), n_poses, rng, q_workspace=q_work,
                                  workspace_points_E=p_work, sigma=total)  # fmt: skip
                q_cal = plan.q
                if sigma or rp:
                    predicted.append(plan.predicted_rms)
            else:
                q_cal = physical_poses(nominal, MeasurementVolume(), n_poses, rng)
            for name, model in calibrations(true, nominal, q_cal, rng, sigma, rp).items():
                checks = per_strip if name == "identified" else 0
                runs = contact_errors(true, model, blade, model_reg, q_scan, path, rng, 0.0, checks)
                for kind, (e, ok) in runs.items():
                    key = name if kind == "merged" else f"{name} + check views"
                    rows[key].append(e)
                    accepted[key] += int(ok)
        extra = f"; planner's predicted point RMS {np.mean(predicted):.4f} mm" if predicted else ""
        print(f" {label} (σ {sigma} mm, RP {rp} mm), {n_poses} {design} poses{extra}:")
        for name, errs in rows.items():
            print(_rms_row(name, errs, f"accepted {accepted[name]}/{seeds}  {goals[name]}"))
    views, used, secs = np.array(CHECK_TIMES).T
    print(
        f"  check views: {views.mean():.0f} per job, {used.sum() / views.sum():.1%} accepted;"
        f" refinement {secs.mean():.2f} s per job ({1e3 * secs.sum() / views.sum():.0f} ms per view)"
    )
    merged, checked = [], []
    for seed in range(seeds):
        rng = np.random.default_rng(500 + seed)
        plan = plan_poses(nominal, MeasurementVolume(), 450, rng, q_workspace=q_work,
                          workspace_points_E=p_work, sigma=SIGMA_CENTRE_TOTAL)  # fmt: skip
        model = calibrations(true, nominal, plan.q, rng, CENTRE_SIGMA, REPEATABILITY)["identified"]
        runs = contact_errors(true, model, blade, model_reg, q_scan, path, rng, REPEATABILITY, per_strip)
        merged.append(runs["merged"][0])
        checked.append(runs["checked"][0])
    note = f"(RP {REPEATABILITY} mm alone: σ 0.030 mm/axis, 0.053 mm 3-D)"
    print(" identified, 450 planned poses, RP also on the scans and the path:")
    print(_rms_row("merged registration", merged, note))
    print(_rms_row("+ check views", checked, note) + "\n")


def ik_speed(true, nominal) -> None:
    path = raster_path(NUCLEAR_SPEC, strips_per_side=10, spacing=1.4)
    T_T_B = tool_in_base(default_belt_frame(), true)
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        plan = plan_joint_path(true.robot, path, nominal_blade_clamping(), T_T_B, nominal=nominal.robot)
        times.append(time.perf_counter() - t0)
    print(f"== Path transformation + IK on the calibrated model: {len(path)} waypoints ==")
    print(
        f"  {min(times):.3f} s best of 3 (goal < 1 s); feasible {plan.feasible}, branch {plan.branch},"
        f" max IK position error {plan.position_error.max():.2e} mm\n"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--trials", type=int, default=100, help="random clampings for the success rate")
    parser.add_argument("--accuracy-trials", type=int, default=5, help="1M-point scans for the accuracy")
    parser.add_argument("--path-seeds", type=int, default=5, help="calibration seeds for the path accuracy")
    parser.add_argument("--check-views", type=int, default=3, help="check views per strip for the path rows")
    parser.add_argument("--corpus-seeds", type=int, default=1, help="seeds per corpus blade and scan")
    parser.add_argument("--corpus-points", type=int, default=20_000, help="points per corpus scan")
    parser.add_argument(
        "--only", default="accuracy,peers,success,corpus,path,ik", help="comma-separated sections to run"
    )
    args = parser.parse_args()
    only = set(args.only.split(","))
    true, nominal = paper_cell()
    blade = nuclear_blade()
    t0 = time.perf_counter()
    model = prepare_model(blade.mesh, np.random.default_rng(0))
    print(
        f"blade {blade.spec.name}: {len(blade.mesh.faces)} faces; registration model"
        f" {len(model.points)} samples,"
        f" built in {time.perf_counter() - t0:.2f} s (once per CAD model)\n"
    )
    surface, _ = sample_surface(blade.mesh, 5.0, np.random.default_rng(9))
    q = blade_scan_poses(nominal, blade, nominal_blade_clamping())
    if "accuracy" in only:
        accuracy(true, blade, model, q, surface, args.accuracy_trials)
    if "peers" in only:
        peers(true, blade, model, q, surface)
    if "success" in only:
        success(true, blade, model, q, surface, args.trials)
    if "corpus" in only:
        corpus(args.corpus_seeds, args.corpus_points, BIG_POINTS)
    if "path" in only:
        path_accuracy(true, nominal, blade, model, q, args.path_seeds, args.check_views)
    if "ik" in only:
        ik_speed(true, nominal)


if __name__ == "__main__":
    main()
