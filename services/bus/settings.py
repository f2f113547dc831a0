"""Bus settings from the environment (prefix ``GRINDCELL_``): mode, endpoints, lease, shared memory.

Tests and the local demo run peers on loopback with multicast scouting off and explicit
``listen``/``connect`` endpoints; a deployment runs clients against a Zenoh router.
Lists are given as JSON, e.g. ``GRINDCELL_CONNECT='["tcp/127.0.0.1:7447"]'``.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, PositiveFloat, PositiveInt
from pydantic_settings import BaseSettings, SettingsConfigDict

#: Bytes per point of a cloud on the bus: three little-endian float32.
BYTES_PER_POINT = 12
#: Room for the frame header and a second message in flight, as a factor on the largest cloud.
POOL_FACTOR = 2
MIB = 1 << 20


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
    shared_memory: bool = Field(default=True, description="Zenoh's shared-memory transport.")
    max_cloud_points: PositiveInt = Field(
        default=2_000_000, description="Largest cloud expected; sizes the shared-memory pool."
    )
    request_timeout_s: PositiveFloat = Field(default=5.0, description="Default reply timeout, s.")
    close_timeout_s: PositiveFloat = Field(default=2.0, description="Deadline of session close, s.")
    log_level: str = "INFO"

    @property
    def shm_pool_bytes(self) -> int:
        """Shared-memory pool: room for ``POOL_FACTOR`` of the largest cloud, whole MiB.

        Messages larger than the pool fall back to fragmented TCP, 2–5× slower (BRIEF §5).
        """
        need = POOL_FACTOR * self.max_cloud_points * BYTES_PER_POINT
        return -(-need // MIB) * MIB
