"""Errors of the bus layer: bad frames, missing services, timeouts and remote refusals."""

from __future__ import annotations

from schemas.bus import ErrorReply


class BusError(RuntimeError):
    """Something on the bus went wrong; the message says what and where."""


class CodecError(ValueError):
    """A payload that is not a valid frame of the expected message (malformed, wrong version,
    checksum mismatch)."""


class ServiceUnavailable(BusError):  # noqa: N818 (the name the design uses)
    """Nobody answered on a key: the service is not running (or died during the request)."""

    def __init__(self, key: str, timeout_s: float) -> None:
        super().__init__(f"no service answered on {key!r} (waited up to {timeout_s:g} s): is it running?")
        self.key = key


class RequestTimeout(BusError):  # noqa: N818
    """A service took the request but did not reply in time."""

    def __init__(self, key: str, timeout_s: float) -> None:
        super().__init__(f"no reply on {key!r} within {timeout_s:g} s")
        self.key = key


class RemoteError(BusError):
    """The service replied with an error."""

    def __init__(self, key: str, reply: ErrorReply) -> None:
        super().__init__(f"{key}: {reply.code}: {reply.message}")
        self.key = key
        self.reply = reply


class UnverifiedReply(BusError):  # noqa: N818
    """Replies came for a signed request but none was signed with its token and named it: forged,
    or from a service that does not sign (nothing of them is used)."""

    def __init__(self, key: str, n: int) -> None:
        super().__init__(
            f"{key}: {n} reply(ies) not signed with the request's token or naming another request: refused"
        )
        self.key = key


class Refused(Exception):  # noqa: N818
    """Raised by a handler for a valid request it will not carry out (becomes a ``refused`` reply)."""
