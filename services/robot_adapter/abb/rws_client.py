"""An HTTP client of Robot Web Services (httpx): one session (cookie) per controller, a deadline
on every request, and one error type naming what failed.

Why httpx and not ``abb-robot-client`` (0.4.0, evaluated): that package speaks RWS 1.0 only
(RobotWare 7 / OmniCore is out of its scope, by its own README), sends its requests without a
timeout (a controller that stops answering blocks the caller for ever), writes jointtargets
rounded to 4 decimals of a degree (1.7e-6 rad: micrometres at the flange) and raises bare
``Exception``. Both RWS versions here share one client with two :class:`Dialect` s.
"""

from __future__ import annotations

import contextlib
import ssl
import threading
from pathlib import Path
from typing import Any

import httpx

from services.bus import Refused
from services.robot_adapter.abb.rws_dialect import Dialect


class ControllerError(Refused):
    """The controller is unreachable, refused the credentials, answered an error, or is not in a
    state to move; the message says which, in one line (becomes a ``refused`` reply)."""


def _auth(dialect: Dialect, user: str, password: str) -> httpx.Auth:
    return httpx.DigestAuth(user, password) if dialect.auth == "digest" else httpx.BasicAuth(user, password)


class RwsClient:
    """Requests to one controller at ``host:port`` in ``dialect``.

    Parameters
    ----------
    verify : for HTTPS (RWS 2.0): a CA bundle file to check the controller's certificate with,
        or False to accept any (the controller's self-signed certificate, not checked).
    timeout_s : deadline of each request (connect, read, write), s.
    """

    def __init__(
        self,
        dialect: Dialect,
        host: str,
        port: int,
        user: str,
        password: str,
        *,
        verify: Path | bool = True,
        timeout_s: float = 1.0,
    ) -> None:
        self.dialect = dialect
        self.base = f"{dialect.scheme}://{host}:{port}"
        self.user = user
        verify_arg: ssl.SSLContext | bool = (
            ssl.create_default_context(cafile=str(verify)) if isinstance(verify, Path) else verify
        )
        self._http = httpx.Client(
            base_url=self.base,
            auth=_auth(dialect, user, password),
            headers={"Accept": dialect.accept},
            timeout=timeout_s,
            verify=verify_arg if dialect.scheme == "https" else True,
        )
        self._lock = threading.Lock()

    def close(self) -> None:
        """End the session (``logout``) and close the connections; errors on the way are ignored."""
        with contextlib.suppress(httpx.HTTPError), self._lock:  # a gone controller ends the session anyway
            self._http.get("logout", params=dict(self.dialect.query))
        self._http.close()

    def _send(self, method: str, path: str, params: dict[str, str], data: dict[str, str] | None) -> Any:
        query = {**dict(self.dialect.query), **params}
        headers = {"Content-Type": self.dialect.form_type} if data is not None else {}
        try:
            with self._lock:
                response = self._http.request(method, path, params=query, data=data, headers=headers)
        except httpx.TimeoutException:
            raise ControllerError(
                f"{self.dialect.label} at {self.base}: no answer to {method} /{path} within "
                f"{self._http.timeout.read} s"
            ) from None
        except httpx.TransportError as exc:
            raise ControllerError(
                f"{self.dialect.label} at {self.base}: connection failed on {method} /{path}: "
                f"{exc or type(exc).__name__}"
            ) from None
        if response.status_code == 401:
            raise ControllerError(
                f"{self.dialect.label} at {self.base}: the controller refused the credentials of "
                f"RWS user {self.user!r} ({self.dialect.auth} authentication)"
            )
        if response.status_code >= 400:
            raise ControllerError(
                f"{self.dialect.label} at {self.base}: {method} /{path} answered "
                f"{response.status_code}{_detail(self.dialect, response)}"
            )
        if response.status_code == 204 or not response.content:
            return None
        try:
            return response.json()
        except ValueError:
            raise ControllerError(
                f"{self.dialect.label} at {self.base}: {method} /{path} answered "
                f"{response.headers.get('content-type', 'no content type')}, not JSON"
            ) from None

    def states(self, path: str, params: dict[str, str] | None = None) -> list[dict[str, Any]]:
        """The state entries of ``GET path``; :class:`ControllerError` on any failure."""
        body = self._send("GET", path, params or {}, None)
        try:
            return self.dialect.states(body)
        except ValueError as exc:
            raise ControllerError(f"{self.dialect.label} at {self.base}: GET /{path}: {exc}") from None

    def state(self, path: str, kind: str, params: dict[str, str] | None = None) -> dict[str, Any]:
        """The first state entry of ``GET path``, which must be of ``_type`` ``kind``."""
        items = self.states(path, params)
        if not items or items[0].get("_type") != kind:
            got = items[0].get("_type") if items else "nothing"
            raise ControllerError(
                f"{self.dialect.label} at {self.base}: GET /{path}: expected {kind}, got {got}"
            )
        return items[0]

    def post(
        self, path: str, params: dict[str, str] | None = None, data: dict[str, str] | None = None
    ) -> None:
        """``POST path`` with a form body; :class:`ControllerError` on any failure."""
        self._send("POST", path, params or {}, data if data is not None else {})


def _detail(dialect: Dialect, response: httpx.Response) -> str:
    """``: <the controller's message>`` from an error body, or nothing."""
    try:
        body = response.json()
        status = body["_embedded"]["status"] if dialect.version == "rws1" else body["status"]
        return f": {status.get('msg') or status.get('code')}"
    except (ValueError, KeyError, TypeError, AttributeError):
        return ""
