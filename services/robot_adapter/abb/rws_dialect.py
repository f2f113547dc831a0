"""The two Robot Web Services dialects: RWS 1.0 (RobotWare 6, IRC5) and RWS 2.0 (RobotWare 7,
OmniCore) — scheme, authentication, media types, resource paths and the response envelope.

Only the resources the driver uses are here; the table of both versions is in ``docs/abb.md``.
RWS 1.0: HTTP, digest auth, ``?json=1`` answered as ``{"_embedded": {"_state": [ … ]}}``,
``rw/panel/ctrlstate``, ``rw/rapid/symbol/data/RAPID/T/M/v`` (write: ``?action=set``),
mastership ``rw/mastership/rapid?action=request|release``. RWS 2.0: HTTPS, basic auth,
``Accept: application/hal+json;v=2.0`` answered as ``{"state": [ … ]}``, ``rw/panel/ctrl-state``,
``rw/rapid/symbol/RAPID/T/M/v/data`` (write: POST there), mastership
``rw/mastership/edit/request|release``. Both keep a session cookie.

Common to both: ``rw/panel/opmode`` (``opmode``), ``rw/rapid/execution`` (``ctrlexecstate``),
``rw/motionsystem/mechunits/ROB_1/jointtarget`` (``rax_1`` … degrees),
``rw/motionsystem/mechunits/ROB_1/robtarget?tool=tool0&wobj=wobj0&coordinate=Base``
(``x y z`` mm, ``q1 … q4`` = w x y z), ``rw/elog/0?lang=en`` (``elog-message`` entries).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

RwsVersion = Literal["rws1", "rws2"]


@dataclass(frozen=True)
class Dialect:
    """How one RWS version spells the same requests."""

    version: RwsVersion
    #: ``http`` or ``https``.
    scheme: str
    #: ``digest`` or ``basic``.
    auth: str
    #: The ``Accept`` header of every request.
    accept: str
    #: The ``Content-Type`` of form bodies (POST).
    form_type: str
    #: Query parameters every request carries (``json=1`` on RWS 1.0).
    query: tuple[tuple[str, str], ...]
    ctrlstate: str
    mastership: str

    @property
    def label(self) -> str:
        """``RWS 1.0 (RobotWare 6)`` or ``RWS 2.0 (RobotWare 7)``."""
        return "RWS 1.0 (RobotWare 6)" if self.version == "rws1" else "RWS 2.0 (RobotWare 7)"

    def symbol(self, task: str, module: str, name: str) -> str:
        """The path of a RAPID variable's value (read with GET, written with :meth:`symbol_set`)."""
        if self.version == "rws1":
            return f"rw/rapid/symbol/data/RAPID/{task}/{module}/{name}"
        return f"rw/rapid/symbol/RAPID/{task}/{module}/{name}/data"

    def symbol_set(self, task: str, module: str, name: str) -> tuple[str, dict[str, str]]:
        """The path and extra query of writing a RAPID variable (form body ``value=…``)."""
        path = self.symbol(task, module, name)
        return (path, {"action": "set"}) if self.version == "rws1" else (path, {})

    def mastership_action(self, action: Literal["request", "release"]) -> tuple[str, dict[str, str]]:
        """The path and extra query of requesting or releasing the mastership the writes need."""
        if self.version == "rws1":
            return self.mastership, {"action": action}
        return f"{self.mastership}/{action}", {}

    def states(self, body: Any) -> list[dict[str, Any]]:
        """The state entries of a JSON response body; ValueError when it has none."""
        try:
            items = body["_embedded"]["_state"] if self.version == "rws1" else body["state"]
        except (KeyError, TypeError):
            where = "_embedded._state" if self.version == "rws1" else "state"
            raise ValueError(f"the response has no {where} list") from None
        if not isinstance(items, list) or not all(isinstance(i, dict) for i in items):
            raise ValueError("the response's state is not a list of objects")
        return items


RWS1 = Dialect(
    version="rws1",
    scheme="http",
    auth="digest",
    accept="application/json",
    form_type="application/x-www-form-urlencoded",
    query=(("json", "1"),),
    ctrlstate="rw/panel/ctrlstate",
    mastership="rw/mastership/rapid",
)
RWS2 = Dialect(
    version="rws2",
    scheme="https",
    auth="basic",
    accept="application/hal+json;v=2.0",
    form_type="application/x-www-form-urlencoded;v=2.0",
    query=(),
    ctrlstate="rw/panel/ctrl-state",
    mastership="rw/mastership/edit",
)
DIALECTS: dict[str, Dialect] = {"rws1": RWS1, "rws2": RWS2}
