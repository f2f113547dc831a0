"""``python -m services.robot_adapter``: the robot on the bus (state, move and sweep queryables) —
the simulated robot, or an ABB controller over Robot Web Services (``GRINDCELL_ROBOT_URL``). The
simulated robot streams its readings as EGM to ``GRINDCELL_ROBOT_EGM_TARGET`` when set."""

from __future__ import annotations

from contextlib import ExitStack

import numpy as np

from schemas.motion import MoveRequest, StateRequest, SweepRequest
from schemas.topics import Topics
from services.bus import Route, ServiceHost, bus_session
from services.cell.simulated import simulated_cell
from services.config import startup
from services.robot_adapter.driver import RobotDriver, SimulatedRobot
from services.robot_adapter.egm.sender import EgmSender
from services.robot_adapter.handlers import move, read_state, sweep
from services.robot_adapter.settings import RobotAdapterSettings


def make_driver(settings: RobotAdapterSettings, stack: ExitStack) -> RobotDriver:
    """The driver ``settings.robot_url`` names (joint limits: the model's); ``stack`` closes it
    (an RWS session logs out: an IRC5 keeps a bounded number of them)."""
    if settings.robot_url == "simulated":
        true, nominal = simulated_cell(settings)
        return SimulatedRobot(
            true,
            nominal,
            np.random.default_rng(settings.robot_seed),
            speed=settings.robot_speed,
            time_scale=settings.robot_time_scale,
            repeatability=settings.robot_repeatability,
        )
    from services.robot_adapter.abb.rws_connect import connect_rws  # httpx: a controller only

    driver = connect_rws(
        settings.robot_url,
        settings.nominal().robot.joint_limits,
        user=settings.robot_rws_user,
        password=settings.robot_rws_password.get_secret_value(),
        ca=settings.robot_rws_ca,
        insecure=settings.robot_rws_insecure,
        timeout_s=settings.robot_rws_timeout_s,
        move_timeout_s=settings.robot_move_timeout_s,
        simulation_truth=settings.robot_simulation_truth,
    )
    stack.callback(driver.close)
    return driver


def main() -> None:
    """Serve ``robot/state``, ``robot/move`` and ``robot/sweep`` until SIGTERM."""
    settings = startup(RobotAdapterSettings, "robot_adapter")
    topics = Topics(settings.cell_id)
    with ExitStack() as stack:
        driver = make_driver(settings, stack)
        if settings.robot_egm_target is not None:
            host_name, port = settings.robot_egm_target.rsplit(":", 1)
            stack.enter_context(
                EgmSender(
                    (host_name, int(port)),
                    driver.read,
                    rate=settings.robot_egm_rate,
                    clock_offset=settings.robot_egm_clock_offset_s,
                )
            )
        session = stack.enter_context(bus_session(settings))
        host = stack.enter_context(ServiceHost(session, topics, "robot_adapter"))
        host.serve(Route(topics.robot_state, (StateRequest,), lambda frame: (read_state(driver), {})))
        host.serve(Route(topics.robot_move, (MoveRequest,), lambda frame: (move(driver, frame.message), {})))
        host.serve(
            Route(topics.robot_sweep, (SweepRequest,), lambda frame: (sweep(driver, frame.message), {}))
        )
        host.wait()


if __name__ == "__main__":
    main()
