"""Signed events: who sent a publication, where the bus itself cannot tell (development peer mode).

A submitter hands each dispatched job a fresh secret (:func:`new_token`, carried in the start
command, which only the served queryable sees); the service signs every event of that job with it:
HMAC-SHA256 of the payload bytes exactly as sent, hex, under ``"mac"`` in the sample's attachment.
The submitter accepts an event only if :func:`verify` holds with the token it dispatched. In the
default secure cell the router's access control already lets only the solver publish events; the
signature also binds an event to one dispatch, so a stale or replayed event of another job fails.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import secrets
from dataclasses import dataclass

import zenoh

#: The attachment field carrying the signature.
MAC_FIELD = "mac"


def new_token() -> str:
    """A fresh per-dispatch secret: 128 random bits, hex."""
    return secrets.token_hex(16)


def sign(token: str, payload: bytes) -> str:
    """HMAC-SHA256 of ``payload`` under ``token``, hex."""
    return hmac.new(token.encode(), payload, hashlib.sha256).hexdigest()


def verify(token: str | None, payload: bytes, mac: str | None) -> bool:
    """Was ``payload`` signed with ``token``? False without a token or a signature."""
    if not token or not mac:
        return False
    return hmac.compare_digest(sign(token, payload), mac)


def mac_of(attachment: zenoh.ZBytes | None) -> str | None:
    """The signature in a sample's attachment (JSON object), or None."""
    if attachment is None:
        return None
    try:
        fields = json.loads(attachment.to_bytes())
    except ValueError:
        return None
    mac = fields.get(MAC_FIELD) if isinstance(fields, dict) else None
    return mac if isinstance(mac, str) else None


@dataclass(frozen=True)
class Signed:
    """A payload as sent and its signature (None: unsigned)."""

    payload: bytes
    mac: str | None

    def signed_by(self, token: str | None) -> bool:
        """Does the signature hold under ``token``?"""
        return verify(token, self.payload, self.mac)
