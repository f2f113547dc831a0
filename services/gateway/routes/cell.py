"""The cell: services present on the bus (liveliness) and the robot's state."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends

from schemas.topics import SERVICES
from services.bus import BusError
from services.gateway.api_models import CellServices, RobotStateOut
from services.gateway.auth import Principal, require
from services.gateway.cellbus import CellBus
from services.gateway.deps import API, BusDep, SettingsDep
from services.gateway.problems import ProblemError, problem_responses

router = APIRouter(prefix=f"{API}/cells", tags=["cell"])


def _cell_bus(cell_id: str, settings: SettingsDep, bus: BusDep) -> CellBus:
    """The bus of the cell ``cell_id`` of the path, if this gateway serves it (else 404)."""
    served = settings.cell_id
    if cell_id != served:
        raise ProblemError("not-found", 404, f"this gateway serves cell {served!r}, not {cell_id!r}")
    return bus


CellBusDep = Annotated[CellBus, Depends(_cell_bus)]


@router.get(
    "/{cell_id}/services",
    operation_id="getCellServices",
    response_model=CellServices,
    summary="The cell's services on the bus",
    responses=problem_responses(401, 403, 404),
)
def services(
    cell_id: str, bus: CellBusDep, _: Annotated[Principal, Depends(require("read"))]
) -> dict[str, Any]:
    """Which services have a liveliness token now, and which of the known ones do not."""
    present = bus.live_services()
    return {"cell_id": cell_id, "present": present, "missing": [s for s in SERVICES if s not in present]}


@router.get(
    "/{cell_id}/robot/state",
    operation_id="getRobotState",
    response_model=RobotStateOut,
    summary="The robot's state",
    responses=problem_responses(401, 403, 404, 503),
)
def robot_state(
    cell_id: str, bus: CellBusDep, _: Annotated[Principal, Depends(require("read"))]
) -> dict[str, Any]:
    """Joint readings and nominal flange pose from the robot adapter (503 if it does not answer)."""
    try:
        state = bus.robot_state()
    except BusError as exc:
        raise ProblemError("robot-unavailable", 503, str(exc), {"Retry-After": "5"}) from None
    return {
        "q": list(state.q),
        "T_B_E": [list(r) for r in state.T_B_E],
        "moving": state.moving,
        "stamp": state.stamp.isoformat(),
    }
