"""``python -m services.gateway``: the gateway under uvicorn (settings from ``GRINDCELL_*``).

HTTPS with ``GRINDCELL_GATEWAY_TLS_CERTIFICATE`` and ``…_TLS_PRIVATE_KEY``; without them only on a
loopback address, unless ``GRINDCELL_GATEWAY_ALLOW_PLAIN_HTTP`` says so.

``--check-config`` prints the effective settings (secrets masked) and exits 0, or names each bad
variable and exits 2, as every service does (:func:`services.config.startup`). A database that
cannot be opened and written (read-only, corrupt), or is missing beside a previous gateway's data,
stops it with one line on stderr and exit 2 (:func:`services.gateway.startup.open_database`).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import uvicorn

from services.config import EXIT_CONFIG, startup
from services.gateway.app import create_app
from services.gateway.settings import GatewaySettings
from services.gateway.startup import StartupError, open_database


def main(argv: Sequence[str] | None = None) -> None:
    """Serve the gateway on ``GRINDCELL_GATEWAY_HOST``:``GRINDCELL_GATEWAY_PORT`` until SIGTERM."""
    settings = startup(GatewaySettings, "gateway", argv)
    try:
        open_database(settings).dispose()
    except StartupError as exc:
        print(f"grindcell gateway: {exc}", file=sys.stderr)
        raise SystemExit(EXIT_CONFIG) from None
    uvicorn.run(
        create_app(settings),
        host=settings.gateway_host,
        port=settings.gateway_port,
        log_level=settings.log_level.lower(),
        # uvicorn's own loggers go through the root handler of setup_logging (JSON, with the ids).
        log_config=None,
        timeout_graceful_shutdown=3,
        # HTTPS when configured; the settings refuse plain HTTP off loopback unless told.
        ssl_certfile=settings.gateway_tls_certificate,
        ssl_keyfile=settings.gateway_tls_private_key,
    )


if __name__ == "__main__":
    main()
