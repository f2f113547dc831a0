"""Line-profile scans: SE(3) interpolation of the robot's pose stream, assembly of timestamped
profiles into a cloud in {S}, and the scanner-to-robot latency estimated from sphere sweeps.
Lengths mm, angles rad, times s."""

from libcal.profiles._latency import LatencyEstimate, Sweep, estimate_latency
from libcal.profiles._profiles import ProfileSet, assemble_profiles, plane_points_S, split_passes
from libcal.profiles._se3 import check_stream, interpolate_poses, se3_exp, se3_log

__all__ = [
    "LatencyEstimate",
    "ProfileSet",
    "Sweep",
    "assemble_profiles",
    "check_stream",
    "estimate_latency",
    "interpolate_poses",
    "plane_points_S",
    "se3_exp",
    "se3_log",
    "split_passes",
]
