"""A small MES-side client of the gateway's REST API (what an MES integration does, in Python)."""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable
from typing import Any

import httpx

FINAL = ("succeeded", "failed", "cancelled", "refused")


class GatewayError(RuntimeError):
    """The gateway answered with a problem document."""

    def __init__(self, problem: dict[str, Any]) -> None:
        super().__init__(f"{problem.get('status')} {problem.get('title')}: {problem.get('detail')}")
        self.problem = problem


class MesClient:
    """Calls the gateway at ``url`` with ``api_key``; every POST carries a fresh Idempotency-Key."""

    def __init__(self, url: str, api_key: str, timeout_s: float = 30.0) -> None:
        self.http = httpx.Client(base_url=url, headers={"X-API-Key": api_key}, timeout=timeout_s)

    def close(self) -> None:
        """Close the connection pool."""
        self.http.close()

    def _check(self, response: httpx.Response) -> httpx.Response:
        if response.status_code >= 400:
            try:
                problem = response.json()
            except ValueError:
                problem = {"status": response.status_code, "title": "error", "detail": response.text}
            raise GatewayError(problem)
        return response

    def get(self, path: str, **params: Any) -> httpx.Response:
        """GET ``path`` (problem → :class:`GatewayError`)."""
        return self._check(self.http.get(path, params=params))

    def post(self, path: str, body: Any = None, key: str | None = None) -> httpx.Response:
        """POST JSON ``body`` with Idempotency-Key ``key`` (default: a fresh one)."""
        headers = {"Idempotency-Key": key or uuid.uuid4().hex}
        return self._check(self.http.post(path, json=body if body is not None else {}, headers=headers))

    def submit_calibration(self, body: dict[str, Any], key: str | None = None) -> dict[str, Any]:
        """POST a calibration job; the accepted job resource."""
        job: dict[str, Any] = self.post("/v1/calibration-jobs", body, key).json()
        return job

    def wait(
        self,
        href: str,
        timeout_s: float,
        on_change: Callable[[dict[str, Any]], None] | None = None,
        poll_s: float = 0.5,
    ) -> dict[str, Any]:
        """Poll ``href`` until its status is final; ``on_change`` sees every new state or progress.

        ``timeout_s`` is the longest the job may go without a change of status or progress (a
        slow machine moves it more slowly, a stuck job not at all), not a limit on its duration.
        """
        deadline = time.monotonic() + timeout_s
        last: tuple[Any, ...] | None = None
        while True:
            resource: dict[str, Any] = self.get(href).json()
            mark = (resource["status"], resource.get("progress"))
            if mark != last:
                deadline = time.monotonic() + timeout_s
                if on_change is not None:
                    on_change(resource)
            last = mark
            if resource["status"] in FINAL:
                return resource
            if time.monotonic() > deadline:
                raise TimeoutError(f"{href} still {resource['status']}, no progress for {timeout_s:g} s")
            time.sleep(poll_s)
