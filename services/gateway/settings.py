"""Gateway settings from the environment (prefix ``GRINDCELL_``): bus, database, data directory, limits."""

from __future__ import annotations

import ipaddress
from pathlib import Path

from pydantic import Field, FilePath, PositiveFloat, PositiveInt, model_validator

from services.bus import BusSettings


def is_loopback(host: str) -> bool:
    """Whether ``host`` (an address or ``localhost``) is reachable only from this machine."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class GatewaySettings(BusSettings):
    """How the gateway joins the bus, where it keeps its state, and its limits."""

    gateway_data_dir: Path = Field(
        default=Path("grindcell-gateway"),
        description="Database (SQLite default), content-addressed files and the calibration store.",
    )
    gateway_new_database: bool = Field(
        default=False,
        description="Start with a new empty SQLite database even though the data folder holds a "
        "previous gateway's files (else a missing database refuses to start).",
    )
    gateway_database_url: str | None = Field(
        default=None,
        description="SQLAlchemy URL (e.g. postgresql+psycopg://…); default SQLite in the data directory.",
    )
    gateway_host: str = Field(
        default="127.0.0.1",
        description="Address uvicorn binds; other than loopback only with TLS (or the plain-HTTP flag).",
    )
    gateway_port: PositiveInt = Field(default=8080, description="Port uvicorn binds.")
    gateway_tls_certificate: FilePath | None = Field(
        default=None, description="PEM certificate (chain) of HTTPS; with gateway_tls_private_key."
    )
    gateway_tls_private_key: FilePath | None = Field(
        default=None, description="PEM private key of gateway_tls_certificate."
    )
    gateway_allow_plain_http: bool = Field(
        default=False,
        description=(
            "Serve plain HTTP on a non-loopback address: API keys and results then cross the "
            "network in clear (a trusted network or a TLS proxy in front only)."
        ),
    )
    gateway_bootstrap_key: str | None = Field(
        default=None, description="An admin API key registered (hashed) at start if not yet known."
    )
    gateway_max_upload_bytes: PositiveInt = Field(default=64 << 20, description="Largest upload, bytes.")
    gateway_max_body_bytes: PositiveInt = Field(
        default=1 << 20, description="Largest body of a request other than an upload (JSON), bytes."
    )
    gateway_cpu_workers: PositiveInt = Field(
        default=2, description="Requests whose CPU-heavy work (parsing, compare, report) runs at once."
    )
    gateway_dispatch_interval_s: PositiveFloat = Field(
        default=0.2, description="How often queued jobs are offered to the solver, s."
    )
    gateway_recovery_wait_s: PositiveFloat = Field(
        default=1.5, description="At start, how long to wait for the services' liveliness tokens, s."
    )
    gateway_solver_grace_s: PositiveFloat = Field(
        default=3.0,
        description="How long a job whose solver left the bus may go unanswered (the bus reachable) "
        "before it is failed, s; meanwhile its state is re-read from the solver.",
    )
    gateway_quiet_job_s: PositiveFloat = Field(
        default=60.0,
        description="A running job that sent no event for this long is asked about (its solver is "
        "still on the bus: an event may have been lost) and, finished, completed from the solver's "
        "kept result, s.",
    )
    solver_archive_dir: Path = Field(
        default=Path("grindcell-runs"),
        description="The calibration solver's archive (the solver's own variable): results are read "
        "only from <dir>/<job_id>/ inside it.",
    )
    gateway_transform_timeout_s: PositiveFloat = Field(
        default=300.0, description="Longest wait for the path transformer's reply, s."
    )
    gateway_kfold: PositiveInt = Field(default=5, description="Folds of the verification of a new result.")
    gateway_retry_after_s: PositiveInt = Field(default=2, description="Retry-After of an accepted job, s.")

    @property
    def tls(self) -> bool:
        """Whether the gateway serves HTTPS."""
        return self.gateway_tls_certificate is not None

    @model_validator(mode="after")
    def _transport(self) -> GatewaySettings:
        if (self.gateway_tls_certificate is None) != (self.gateway_tls_private_key is None):
            raise ValueError("gateway_tls_certificate, gateway_tls_private_key: give both or neither")
        if not self.tls and not self.gateway_allow_plain_http and not is_loopback(self.gateway_host):
            raise ValueError(
                f"gateway_host: {self.gateway_host} is not loopback, and plain HTTP would carry the "
                "API keys in clear; give gateway_tls_certificate and gateway_tls_private_key "
                "(deploy/make-secrets.sh makes them), or set gateway_allow_plain_http"
            )
        return self

    @property
    def database_url(self) -> str:
        """The configured URL, or SQLite at ``<data dir>/gateway.sqlite3``."""
        if self.gateway_database_url:
            return self.gateway_database_url
        return f"sqlite:///{(self.gateway_data_dir / 'gateway.sqlite3').resolve()}"
