"""``python -m services.gateway``: the gateway under uvicorn (settings from ``GRINDCELL_*``)."""

from __future__ import annotations

import uvicorn

from services.bus import configure_logging
from services.gateway.app import create_app
from services.gateway.settings import GatewaySettings


def main() -> None:
    """Serve the gateway on ``GRINDCELL_GATEWAY_HOST``:``GRINDCELL_GATEWAY_PORT`` until SIGTERM."""
    settings = GatewaySettings()
    configure_logging(settings.log_level)
    uvicorn.run(
        create_app(settings),
        host=settings.gateway_host,
        port=settings.gateway_port,
        log_level=settings.log_level.lower(),
        timeout_graceful_shutdown=3,
    )


if __name__ == "__main__":
    main()
