"""The bus layer: Zenoh sessions from settings, the binary codec, request/reply and service hosting."""

from services.bus.codec import Frame, decode, encode
from services.bus.errors import (
    BusError,
    CodecError,
    Refused,
    RemoteError,
    RequestTimeout,
    ServiceUnavailable,
)
from services.bus.host import ServiceHost, configure_logging
from services.bus.presence import live_services
from services.bus.rpc import Route, publish, request
from services.bus.session import bus_session, zenoh_config
from services.bus.settings import BusSettings

__all__ = [
    "BusError",
    "BusSettings",
    "CodecError",
    "Frame",
    "Refused",
    "RemoteError",
    "RequestTimeout",
    "Route",
    "ServiceHost",
    "ServiceUnavailable",
    "bus_session",
    "configure_logging",
    "decode",
    "encode",
    "live_services",
    "publish",
    "request",
    "zenoh_config",
]
