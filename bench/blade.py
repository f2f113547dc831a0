"""Blade benchmark (issue 5): registration accuracy, success rate, 1M-point timing against Open3D's
pipelines, end-to-end path accuracy with three calibrations, and path inverse-kinematics speed.

Run: ``python bench/blade.py [--trials 100] [--accuracy-trials 5] [--path-seeds 5]``.

Set-up: the seed's cell (IRB6650S with Table II errors, the IV-A scanner pose), the 900 mm nuclear
blade clamped 60 mm out on the flange with a random error (±3 mm per axis, up to 3°), four views
(two per side) ray cast by an area scanner at the origin of {S} (σ_z = 0.02 mm along the ray,
incidence ≤ 75°), the clamping fixture in view as clutter, 0.1 % stray points. "RMS over the blade"
is the RMS distance between the registered and the true placement of 20k points spread uniformly
over the blade's surface. Timings are wall clock on whatever else the machine is running; the
registration model of the CAD mesh is built once per blade (its time is printed, not counted).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import open3d as o3d
import small_gicp

from libcal import CellModel, MeasurementVolume
from libcal.blade import NUCLEAR_SPEC, Blade, nuclear_blade, raster_path, sample_surface
from libcal.frames import invert, transform_points
from libcal.identification import Observations, calibrate_identified, calibrate_paper, linear_initial_model
from libcal.kinematics import forward_kinematics
from libcal.noise import repeatability_sigma
from libcal.path import T_T_P_CONTACT, default_belt_frame, plan_joint_path, tool_in_base
from libcal.registration import RegistrationModel, prepare_model, register_scan, scan_to_flange
from libcal.simulation import (
    BladeScan,
    BladeScanner,
    blade_scan_poses,
    clamp_fixture,
    measure_centres,
    nominal_blade_clamping,
    paper_cell,
    physical_poses,
    random_clamping,
    scan_blade,
)

CENTRE_SIGMA = 0.015
REPEATABILITY = 0.11
BIG = BladeScanner(n_x=1080, n_y=640)  # ≈ 1.0M points over the four views
SMALL = BladeScanner()  # ≈ 140k points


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


def calibrations(true: CellModel, nominal: CellModel, rng: np.random.Generator) -> dict[str, CellModel]:
    q = physical_poses(nominal, MeasurementVolume(), 80, rng)
    c = measure_centres(true, q, rng, centre_sigma=CENTRE_SIGMA, repeatability=REPEATABILITY)
    obs = Observations(q, c)
    return {
        "identified": calibrate_identified(obs, nominal).model,
        "paper": calibrate_paper(obs, nominal).model,
        "nominal": linear_initial_model(nominal, obs),
    }


def contact_errors(true, model, blade, model_reg, q_scan, path, rng, repeatability: float):
    """True contact points in {T} (intended: the origin) and whether registration and path were accepted."""
    T_true = random_clamping(nominal_blade_clamping(), rng)
    scan: BladeScan = scan_blade(
        true, q_scan, blade.mesh, T_true, rng, scanner=SMALL, fixture_E=clamp_fixture(blade.spec),
        repeatability=repeatability,
    )  # fmt: skip
    res = register_scan(model_reg, model, scan.points_S, scan.pose_index, scan.q)
    T_T_S = default_belt_frame()  # the belt is fixed in the world frame {S}
    plan = plan_joint_path(
        model.robot, path, res.T_E_W, tool_in_base(T_T_S, model), nominal=paper_cell()[1].robot
    )
    T_B_E = forward_kinematics(true.robot, plan.q)
    if repeatability > 0:
        T_B_E[:, :3, 3] += rng.normal(0.0, repeatability_sigma(repeatability), (len(T_B_E), 3))
    T_T_P = T_T_S @ true.T_S_B @ T_B_E @ T_true @ path.T_W_P
    return np.asarray(T_T_P[:, :3, 3] - T_T_P_CONTACT[:3, 3]), res.accepted and plan.feasible


def path_accuracy(true, nominal, blade, model_reg, q_scan, seeds: int) -> None:
    path = raster_path(NUCLEAR_SPEC, strips_per_side=8, spacing=10.0)
    print(
        f"== Path accuracy end to end: calibrate (80 physical poses, σ {CENTRE_SIGMA} mm,"
        f" RP {REPEATABILITY} mm)"
        f" → scan → register → IK → run on the true robot; {len(path)} waypoints, {seeds} seeds =="
    )
    rows: dict[str, list[np.ndarray]] = {"identified": [], "paper": [], "nominal": []}
    rows_rp: dict[str, list[np.ndarray]] = {"identified": []}
    accepted = dict.fromkeys(rows, 0)
    for seed in range(seeds):
        rng = np.random.default_rng(400 + seed)
        models = calibrations(true, nominal, rng)
        for name, model in models.items():
            e, ok = contact_errors(true, model, blade, model_reg, q_scan, path, rng, 0.0)
            rows[name].append(e)
            accepted[name] += int(ok)
        rows_rp["identified"].append(
            contact_errors(true, models["identified"], blade, model_reg, q_scan, path, rng, REPEATABILITY)[0]
        )
    goals = {"identified": "goal ≤ 0.05 mm RMS", "paper": "", "nominal": "expect > 1 mm"}
    for name, errs in rows.items():
        e = np.concatenate(errs)
        d = np.linalg.norm(e, axis=1)
        print(
            f"  {name:10s} 3-D RMS {np.sqrt(np.mean(d**2)):.4f} mm, max {d.max():.4f} mm;"
            f" along the belt normal RMS {np.sqrt(np.mean(e[:, 2] ** 2)):.4f} mm;"
            f" accepted {accepted[name]}/{seeds}   {goals[name]}"
        )
    e = np.concatenate(rows_rp["identified"])
    d = np.linalg.norm(e, axis=1)
    print(
        f"  identified, with the robot's repeatability at the scan poses and on the path: 3-D RMS"
        f" {np.sqrt(np.mean(d**2)):.4f} mm (RP {REPEATABILITY} mm alone: σ 0.030 mm/axis, 0.053 mm 3-D)\n"
    )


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
    args = parser.parse_args()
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
    accuracy(true, blade, model, q, surface, args.accuracy_trials)
    peers(true, blade, model, q, surface)
    success(true, blade, model, q, surface, args.trials)
    path_accuracy(true, nominal, blade, model, q, args.path_seeds)
    ik_speed(true, nominal)


if __name__ == "__main__":
    main()
