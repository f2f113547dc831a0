"""A calibration job across the real processes equals the in-process library call."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from tests_integration_support import joint_targets

from libcal.identification import calibrate_from_scans
from libcal.simulation import paper_cell
from schemas.jobs import ProgressEvent, StartCalibration
from services.cell.client import JobFollower, submit

N_POSES = 14


def test_job_over_zenoh_equals_the_library_call(cell) -> None:
    follower = JobFollower(cell.session, cell.topics)
    job = StartCalibration(job_id="j1", poses=joint_targets(N_POSES, 3), seed=5)
    assert submit(cell.session, cell.topics, job).state == "accepted"
    progress: list[ProgressEvent] = []
    result = follower.wait("j1", timeout_s=30.0, on_progress=progress.append)
    assert result.state == "succeeded", result.error
    measured = [p for p in progress if p.state == "measuring"]
    assert [p.pose_index for p in measured] == list(range(N_POSES))
    assert all(p.centre_S is not None for p in measured)

    dataset = json.loads(Path(result.dataset or "").read_text())
    folder = Path(result.dataset or "").parent
    q = np.array([o["q"] for o in dataset["observations"]])
    clouds = [np.load(folder / o["cloud"]) for o in dataset["observations"]]
    assert all(c.dtype == np.float32 for c in clouds)
    _, nominal = paper_cell()
    local = calibrate_from_scans(q, clouds, nominal, np.random.default_rng(5)).result

    assert result.result is not None
    remote = np.array([p.delta for p in result.result.parameters])
    np.testing.assert_allclose(remote, local.delta, rtol=0, atol=1e-9)
    assert result.result.identified == tuple(local.identified)
    assert abs(result.result.residual_rms - local.rms) < 1e-9
    # The robot reported its readings and the controller's nominal pose with each observation.
    assert all("T_B_E" in o for o in dataset["observations"])
    follower.close()
