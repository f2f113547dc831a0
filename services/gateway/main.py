"""``python -m services.gateway``: the gateway under uvicorn (settings from ``GRINDCELL_*``).

HTTPS with ``GRINDCELL_GATEWAY_TLS_CERTIFICATE`` and ``…_TLS_PRIVATE_KEY``; without them only on a
loopback address, unless ``GRINDCELL_GATEWAY_ALLOW_PLAIN_HTTP`` says so.

``--check-config`` prints the effective settings (secrets masked) and exits 0, or names each bad
variable and exits 2, as every service does (:func:`services.config.startup`).
"""

from __future__ import annotations

from collections.abc import Sequence

import uvicorn

from services.config import startup
from services.gateway.app import create_app
from services.gateway.settings import GatewaySettings


def main(argv: Sequence[str] | None = None) -> None:
    """Serve the gateway on ``GRINDCELL_GATEWAY_HOST``:``GRINDCELL_GATEWAY_PORT`` until SIGTERM."""
    settings = startup(GatewaySettings, "gateway", argv)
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
