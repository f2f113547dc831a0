"""``python -m services.calibration_solver``: calibration jobs over the bus.

Serves ``calibration/job`` (start/cancel/status query), publishes ``calibration/progress`` and
``calibration/result``, and watches the adapters' liveliness tokens.
"""

from __future__ import annotations

from schemas.jobs import CancelCalibration, QueryCalibration, StartCalibration
from schemas.topics import Topics
from services.bus import Route, ServiceHost, bus_session
from services.calibration_solver.runner import JobRunner
from services.calibration_solver.settings import SolverSettings
from services.config import startup

#: Of the 5 s a service has to exit after SIGTERM, what a running job gets to publish its end.
JOB_STOP_TIMEOUT_S = 1.5


def main() -> None:
    """Serve jobs until SIGTERM; the prior is the configured robot in its set-up."""
    settings = startup(SolverSettings, "calibration_solver")
    topics = Topics(settings.cell_id)
    nominal = settings.nominal()
    with bus_session(settings) as session, ServiceHost(session, topics, "calibration_solver") as host:
        runner = JobRunner(session, topics, settings, nominal)
        host.serve(
            Route(
                topics.calibration_job,
                (StartCalibration, CancelCalibration, QueryCalibration),
                runner.command,
            )
        )
        host.on_liveliness(runner.on_liveliness)
        host.wait()
        runner.shutdown(JOB_STOP_TIMEOUT_S)


if __name__ == "__main__":
    main()
