"""The engines' shared parts: the worker loop (kick, stop, a failing step) and who holds the cell."""

from __future__ import annotations

import threading
from pathlib import Path

from sqlalchemy import select

from services.gateway.cellowner import CellOwner
from services.gateway.db import CalibrationJob, Database, Registration
from services.gateway.worker import Worker


class Counting(Worker):
    def __init__(self) -> None:
        super().__init__("test-worker", interval_s=30.0, join_s=5.0)
        self.steps = 0
        self.stepped = threading.Event()

    def step(self) -> None:
        self.steps += 1
        self.stepped.set()
        if self.steps == 2:
            raise RuntimeError("a failing step is logged, the loop goes on")


def test_a_kick_runs_a_step_now_and_a_failing_step_does_not_end_the_loop() -> None:
    worker = Counting()
    worker.start_loop()
    try:
        for expected in (1, 2, 3):
            assert worker.stepped.wait(5.0), f"step {expected} did not run"
            worker.stepped.clear()
            assert worker.steps == expected
            worker.kick()  # the interval is 30 s: only the kick makes the next step come
    finally:
        worker.stop()
    assert worker._thread is not None and not worker._thread.is_alive()


def _job(status: str) -> CalibrationJob:
    return CalibrationJob(
        id=f"cj-{status}",
        cell_id="c",
        status=status,
        job_order="o",
        equipment="e",
        blade_serial=None,
        request={},
    )


def _registration(status: str) -> Registration:
    return Registration(
        id=f"br-{status}",
        cell_id="c",
        status=status,
        job_order="o",
        equipment="e",
        blade_serial=None,
        request={},
        calibration_cell="c",
        calibration_version=1,
    )


def test_the_cell_is_held_by_an_active_job_or_a_running_registration(tmp_path: Path) -> None:
    db = Database(f"sqlite:///{tmp_path / 'g.sqlite3'}")
    owner = CellOwner()
    released: list[int] = []
    owner.on_release(lambda: released.append(1))
    with db.session() as s:
        s.add_all([_job("queued"), _job("succeeded"), _registration("queued"), _registration("failed")])
    with db.session() as s:
        assert owner.holder(s) is None
        s.add(_job("cancelling"))
    with db.session() as s:
        assert owner.holder(s) == "calibration job cj-cancelling is active"
        s.delete(s.scalars(select(CalibrationJob).where(CalibrationJob.id == "cj-cancelling")).one())
        s.add(_registration("running"))
    with db.session() as s:
        assert owner.holder(s) == "registration br-running is running"
    owner.released()
    assert released == [1]
    db.dispose()
