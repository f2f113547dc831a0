"""Gateway settings from the environment (prefix ``GRINDCELL_``): bus, database, data directory, limits."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, PositiveFloat, PositiveInt

from services.bus import BusSettings


class GatewaySettings(BusSettings):
    """How the gateway joins the bus, where it keeps its state, and its limits."""

    gateway_data_dir: Path = Field(
        default=Path("grindcell-gateway"),
        description="Database (SQLite default), content-addressed files and the calibration store.",
    )
    gateway_database_url: str | None = Field(
        default=None,
        description="SQLAlchemy URL (e.g. postgresql+psycopg://…); default SQLite in the data directory.",
    )
    gateway_host: str = Field(default="127.0.0.1", description="Address uvicorn binds.")
    gateway_port: PositiveInt = Field(default=8080, description="Port uvicorn binds.")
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
    gateway_transform_timeout_s: PositiveFloat = Field(
        default=300.0, description="Longest wait for the path transformer's reply, s."
    )
    gateway_kfold: PositiveInt = Field(default=5, description="Folds of the verification of a new result.")
    gateway_retry_after_s: PositiveInt = Field(default=2, description="Retry-After of an accepted job, s.")

    @property
    def database_url(self) -> str:
        """The configured URL, or SQLite at ``<data dir>/gateway.sqlite3``."""
        if self.gateway_database_url:
            return self.gateway_database_url
        return f"sqlite:///{(self.gateway_data_dir / 'gateway.sqlite3').resolve()}"
