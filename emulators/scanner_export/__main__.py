"""``python -m emulators.scanner_export FOLDER``: answer each ``<n>.trigger`` with a scan ``<n>.<ext>``.

The scan is a simulated area scan of the criterion sphere at ``--centre`` (mm in {S}), or with
``--from-trigger-pose`` where the seed paper's true cell (``T_S_B``, ``c_E``) puts it at the
flange pose the trigger carries (if it carries one); it is written (``services.io.write_cloud``:
atomically) after ``--delay`` s. Triggers whose numbers are in ``--ignore`` get no answer (a
scanner that missed its trigger).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from libcal.simulation import paper_cell, scan_area
from services.io.pointclouds import write_cloud


def main() -> None:
    ap = argparse.ArgumentParser(prog="python -m emulators.scanner_export", description=__doc__)
    ap.add_argument("folder", type=Path)
    ap.add_argument("--format", default="ply", choices=["ply", "pcd", "csv", "e57", "npy"])
    ap.add_argument("--centre", type=float, nargs=3, default=[5.0, -3.0, 250.0])
    ap.add_argument("--delay", type=float, default=0.05)
    ap.add_argument("--ignore", type=int, nargs="*", default=[])
    ap.add_argument("--pitch-scale", type=float, default=4.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--from-trigger-pose", action="store_true")
    a = ap.parse_args()
    true, _ = paper_cell()
    rng = np.random.default_rng(a.seed)
    done: set[str] = set()
    while True:
        for trigger in sorted(a.folder.glob("*.trigger")):
            if trigger.name in done:
                continue
            done.add(trigger.name)
            n = int(trigger.stem)
            if n in a.ignore:
                continue
            time.sleep(a.delay)
            centre, stem = np.array(a.centre), np.array([0.0, 0.0, 1.0])
            pose = json.loads(trigger.read_text()).get("pose") or {}
            if a.from_trigger_pose and pose.get("T_B_E") is not None:
                T_S_E = true.T_S_B @ np.array(pose["T_B_E"])
                centre = T_S_E[:3, :3] @ true.c_E + T_S_E[:3, 3]
                stem = (T_S_E[:3, 3] - centre) / np.linalg.norm(T_S_E[:3, 3] - centre)
            cloud = scan_area(centre, stem, rng, pitch_scale=a.pitch_scale)
            write_cloud(a.folder / f"{n:06d}.{a.format}", cloud.points)
        time.sleep(0.01)


if __name__ == "__main__":  # not when a worker process (anyio, multiprocessing) re-imports the main module
    main()
