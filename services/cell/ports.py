"""Free loopback ports for a local cell (the demo, the integration tests and the benchmarks)."""

from __future__ import annotations

import socket


def free_port() -> int:
    """A port that was free on 127.0.0.1 just now (the system's pick)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def free_base_port(n: int = 4) -> int:
    """A port p such that p..p+n-1 were free on 127.0.0.1 just now."""
    while True:
        base = free_port()
        if base + n < 65535 and all(_free(base + i) for i in range(n)):
            return base


def _free(port: int) -> bool:
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True
