"""The container healthcheck: is this container's service up?

``python -m services.healthcheck [SERVICE]`` exits 0 when the service answers: the gateway its
``/healthz`` on ``GRINDCELL_GATEWAY_PORT``, a bus service its own liveliness token, looked up
through the router with the service's own settings (and so its own identity). Without
``SERVICE`` the service is read from the container's command line (``grindcell-<service>``).
"""

from __future__ import annotations

import argparse
import ssl
import sys
import urllib.request
from pathlib import Path
from typing import Final, cast

import zenoh

from schemas.topics import SERVICES, Service, Topics
from services.bus.session import close_session, zenoh_config
from services.config import ConfigError, load, settings_class
from services.gateway.settings import GatewaySettings

#: How long a check may take, s (below the image's HEALTHCHECK timeout).
TIMEOUT_S: Final = 3.0


def service_of_command(cmdline: bytes) -> str:
    """The service named by a NUL-separated command line (``grindcell-<s>`` or ``services.<s>``)."""
    for arg in cmdline.decode(errors="replace").split("\0"):
        name = Path(arg).name.removeprefix("grindcell-").removeprefix("services.")
        if name in (*SERVICES, "gateway"):
            return name
    raise ValueError(f"no grindcell service in the command line {cmdline!r}")


def gateway_healthy(port: int, tls: bool = False) -> bool:
    """``GET /healthz`` on the loopback answers 200 (over HTTPS if ``tls``: the process's own
    certificate on the loopback, so it is not verified)."""
    scheme, context = "http", None
    if tls:
        scheme, context = "https", ssl.create_default_context()
        context.check_hostname, context.verify_mode = False, ssl.CERT_NONE
    try:
        url = f"{scheme}://127.0.0.1:{port}/healthz"
        with urllib.request.urlopen(url, timeout=TIMEOUT_S, context=context) as reply:
            return int(reply.status) == 200
    except OSError:
        return False


def token_present(service: str) -> bool:
    """The service's liveliness token is on the bus, seen with its own settings."""
    settings = load(settings_class(service))
    key = Topics(settings.cell_id).alive(cast(Service, service))
    session = zenoh.open(zenoh_config(settings))
    try:
        return any(r.ok is not None for r in session.liveliness().get(key, timeout=TIMEOUT_S))
    finally:
        close_session(session, settings.close_timeout_s)


def main(argv: list[str] | None = None) -> None:
    """Exit 0 if healthy, 1 if not (with the reason on stderr)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("service", nargs="?", help="Default: from the command line of process 1.")
    service = parser.parse_args(argv).service or service_of_command(Path("/proc/1/cmdline").read_bytes())
    try:
        if service == "gateway":
            gateway = load(GatewaySettings)
            healthy = gateway_healthy(gateway.gateway_port, gateway.tls)
        else:
            healthy = token_present(service)
    except (ConfigError, zenoh.ZError) as exc:
        print(f"{service}: unhealthy: {exc}", file=sys.stderr)
        raise SystemExit(1) from None
    if not healthy:
        print(f"{service}: unhealthy: not answering", file=sys.stderr)
    raise SystemExit(0 if healthy else 1)


if __name__ == "__main__":
    main()
