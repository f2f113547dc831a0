"""Which services of a cell are alive, from their liveliness tokens."""

from __future__ import annotations

import zenoh

from schemas.topics import Topics


def live_services(session: zenoh.Session, topics: Topics, timeout_s: float = 1.0) -> list[str]:
    """Names of the services whose tokens are alive now, sorted."""
    names = set()
    for reply in session.liveliness().get(topics.alive_any, timeout=timeout_s):
        if reply.ok is not None:
            names.add(topics.service_of(str(reply.ok.key_expr)))
    return sorted(names)
