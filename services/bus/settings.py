"""Bus settings from the environment (prefix ``GRINDCELL_``): mode, endpoints, lease, shared memory.

Tests and the local demo run peers on loopback with multicast scouting off and explicit
``listen``/``connect`` endpoints; a deployment runs clients against a Zenoh router.
Lists are given as JSON, e.g. ``GRINDCELL_CONNECT='["tcp/127.0.0.1:7447"]'``.

Any field can also come from a secret file named like its variable in lower case
(``/run/secrets/grindcell_password``) in ``GRINDCELL_SECRETS_DIR`` (default ``/run/secrets``,
read only where it exists); the environment wins over a file.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

from pydantic import Field, FilePath, PositiveFloat, PositiveInt, SecretStr, field_validator, model_validator
from pydantic_settings import (
    BaseSettings,
    PydanticBaseSettingsSource,
    SecretsSettingsSource,
    SettingsConfigDict,
)

from services.logs import LogFormat

#: Bytes per point of a cloud on the bus: three little-endian float32.
BYTES_PER_POINT = 12
#: Room for the frame header and a second message in flight, as a factor on the largest cloud.
POOL_FACTOR = 2
MIB = 1 << 20
#: The variable naming the folder of secret files, and its default.
SECRETS_DIR_VARIABLE = "GRINDCELL_SECRETS_DIR"
DEFAULT_SECRETS_DIR = Path("/run/secrets")


class BusSettings(BaseSettings):
    """How a process joins a cell's bus."""

    model_config = SettingsConfigDict(env_prefix="GRINDCELL_", extra="ignore", frozen=True)

    cell_id: str = Field(default="cell1", description="The cell whose keys this process serves.")
    mode: Literal["peer", "client"] = "peer"
    listen: tuple[str, ...] = Field(default=(), description="Zenoh endpoints to listen on.")
    connect: tuple[str, ...] = Field(default=(), description="Zenoh endpoints to connect to.")
    multicast_scouting: bool = False
    lease_ms: PositiveInt = Field(
        default=10_000, description="Transport lease: a frozen peer is declared gone after it, ms."
    )
    shared_memory: bool = Field(
        default=True,
        description="Zenoh's shared-memory transport, and a pool the frames are written into (same host).",
    )
    max_cloud_points: PositiveInt = Field(
        default=2_000_000, description="Largest cloud expected; sizes the shared-memory pools."
    )
    request_timeout_s: PositiveFloat = Field(default=5.0, description="Default reply timeout, s.")
    close_timeout_s: PositiveFloat = Field(default=2.0, description="Deadline of session close, s.")
    log_level: Literal["DEBUG", "INFO", "WARNING", "ERROR", "CRITICAL"] = Field(
        default="INFO", description="Any case: info, INFO."
    )
    log_format: LogFormat = Field(
        default="auto",
        description="json: one object per line, with job and correlation ids; auto: json unless a TTY.",
    )
    username: str | None = Field(default=None, description="Zenoh username/password authentication.")
    password: SecretStr | None = Field(default=None, description="The password of ``username``.")
    tls_root_ca: FilePath | None = Field(
        default=None, description="CA certificate that signed the router's (tls/ endpoints)."
    )
    tls_certificate: FilePath | None = Field(
        default=None, description="This client's certificate for mutual TLS (its CN is its identity)."
    )
    tls_private_key: FilePath | None = Field(default=None, description="The key of ``tls_certificate``.")

    @classmethod
    def settings_customise_sources(
        cls,
        settings_cls: type[BaseSettings],
        init_settings: PydanticBaseSettingsSource,
        env_settings: PydanticBaseSettingsSource,
        dotenv_settings: PydanticBaseSettingsSource,
        file_secret_settings: PydanticBaseSettingsSource,
    ) -> tuple[PydanticBaseSettingsSource, ...]:
        """Arguments, then the environment, then secret files (if their folder exists)."""
        folder = Path(os.environ.get(SECRETS_DIR_VARIABLE) or DEFAULT_SECRETS_DIR)
        if not folder.is_dir():
            return init_settings, env_settings
        return init_settings, env_settings, SecretsSettingsSource(settings_cls, secrets_dir=folder)

    @field_validator("log_level", mode="before")
    @classmethod
    def _upper(cls, value: object) -> object:
        return value.upper() if isinstance(value, str) else value

    @model_validator(mode="after")
    def _consistent(self) -> BusSettings:
        if self.mode == "client" and not self.connect:
            raise ValueError("connect: client mode needs the router's endpoint (GRINDCELL_CONNECT)")
        if (self.username is None) != (self.password is None):
            raise ValueError("username, password: give both or neither")
        if (self.tls_certificate is None) != (self.tls_private_key is None):
            raise ValueError("tls_certificate, tls_private_key: give both or neither")
        if self.tls_root_ca is None and any(e.startswith("tls/") for e in (*self.connect, *self.listen)):
            raise ValueError("tls_root_ca: a tls/ endpoint needs the CA certificate (GRINDCELL_TLS_ROOT_CA)")
        return self

    @property
    def shm_pool_bytes(self) -> int:
        """Shared-memory pool: room for ``POOL_FACTOR`` of the largest cloud, whole MiB.

        The size of the session's frame pool (:class:`services.bus.shm.ShmPool`) and of Zenoh's own
        transport pool. A frame that does not fit goes without shared memory (copied by Zenoh,
        fragmented over TCP): same bytes, 2–5× slower (BRIEF §5).
        """
        need = POOL_FACTOR * self.max_cloud_points * BYTES_PER_POINT
        return -(-need // MIB) * MIB
