"""Start-up configuration of every service: load it or fail naming the variable, and a self-check.

Settings come only from the environment (prefix ``GRINDCELL_``) and secret files (see
:class:`services.bus.BusSettings`). :func:`startup` is what a service's ``main()`` calls: it
answers ``--check-config`` (print the effective settings without secrets, exit 0, or the errors,
exit 2) and otherwise returns the settings with logging set up. ``python -m services.config
[SERVICE ...]`` checks any services' settings (all by default) without starting them.
"""

from __future__ import annotations

import argparse
import importlib
import json
import re
import sys
from collections.abc import Mapping, Sequence
from typing import Any, Final, TypeVar

from pydantic import SecretStr, ValidationError

from services.bus.settings import BusSettings
from services.logs import setup_logging

S = TypeVar("S", bound=BusSettings)

#: Each service's settings class, imported only when asked for.
SETTINGS: Final[Mapping[str, str]] = {
    "robot_adapter": "services.robot_adapter.settings:RobotAdapterSettings",
    "scanner_adapter": "services.scanner_adapter.settings:ScannerAdapterSettings",
    "calibration_solver": "services.calibration_solver.settings:SolverSettings",
    "path_transformer": "services.path_transformer.settings:PathTransformerSettings",
    "gateway": "services.gateway.settings:GatewaySettings",
}
#: Exit code of a configuration error (as argparse's for bad arguments).
EXIT_CONFIG = 2
#: Fields whose values are never shown (a private key's *path* is shown).
_SECRET_NAME = re.compile(r"password|secret|token|(?<!private)_key$", re.IGNORECASE)
_URL_PASSWORD = re.compile(r"(?<=://)([^:/@]+):[^@]*@")
_MASK = "********"


class ConfigError(Exception):
    """The settings are invalid; ``lines`` name each variable and what is wrong with it."""

    def __init__(self, lines: list[str]) -> None:
        super().__init__("\n".join(lines))
        self.lines = lines


def settings_class(service: str) -> type[BusSettings]:
    """The settings class of ``service`` (a key of :data:`SETTINGS`)."""
    if service not in SETTINGS:
        raise ValueError(f"service: unknown {service!r}; choose one of {list(SETTINGS)}")
    module, name = SETTINGS[service].split(":")
    cls: type[BusSettings] = getattr(importlib.import_module(module), name)
    return cls


def env_name(cls: type[BusSettings], field: str) -> str:
    """The environment variable of ``field``: the prefix and the name in capitals."""
    return f"{cls.model_config.get('env_prefix', '')}{field}".upper()


def load(cls: type[S]) -> S:
    """``cls()`` from the environment and secret files.

    Raises
    ------
    ConfigError
        A value is missing or invalid; each line names its variable (``GRINDCELL_...``).
    """
    try:
        return cls()
    except ValidationError as exc:
        lines = []
        for error in exc.errors():
            field = str(error["loc"][0]) if error["loc"] else ""
            message = str(error["msg"]).removeprefix("Value error, ")
            if not field and ":" in message:  # a model check names its fields first: "a, b: why"
                names, message = message.split(":", 1)
                field = names.split(",")[0].strip()
            where = env_name(cls, field) if field in cls.model_fields else cls.__name__
            lines.append(f"{where}: {message.strip()}")
        raise ConfigError(lines) from None


def _shown(name: str, value: Any) -> Any:
    if value is None:
        return None
    if isinstance(value, SecretStr) or _SECRET_NAME.search(name):
        return _MASK
    if isinstance(value, str):
        return _URL_PASSWORD.sub(rf"\1:{_MASK}@", value)
    return json.loads(json.dumps(value, default=str))


def effective(settings: BusSettings) -> dict[str, Any]:
    """Every setting by its variable, secrets masked (passwords, keys, a URL's password)."""
    cls = type(settings)
    return {env_name(cls, f): _shown(f, getattr(settings, f)) for f in cls.model_fields}


def _report(service: str, exc: ConfigError) -> int:
    for line in exc.lines:
        print(f"{service}: configuration error: {line}", file=sys.stderr)
    return EXIT_CONFIG


def check(service: str) -> int:
    """Print ``service``'s effective settings (exit code 0) or its errors on stderr (2)."""
    try:
        settings = load(settings_class(service))
    except ConfigError as exc:
        return _report(service, exc)
    print(json.dumps({"service": service, "settings": effective(settings)}, indent=2))
    return 0


def startup(cls: type[S], service: str, argv: Sequence[str] | None = None) -> S:
    """A service's settings, logging set up; ``--check-config`` checks and exits instead.

    An invalid configuration exits with :data:`EXIT_CONFIG` and one line per bad variable.
    """
    parser = argparse.ArgumentParser(prog=f"grindcell-{service}", description=f"The {service} service.")
    parser.add_argument(
        "--check-config", action="store_true", help="Print the effective settings (no secrets) and exit."
    )
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if args.check_config:
        raise SystemExit(check(service))
    try:
        settings = load(cls)
    except ConfigError as exc:
        raise SystemExit(_report(service, exc)) from None
    setup_logging(settings.log_level, settings.log_format, service)
    return settings


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m services.config [SERVICE ...]``: check services' settings; exit 2 if any fails."""
    parser = argparse.ArgumentParser(description="Check the services' settings without starting them.")
    parser.add_argument("services", nargs="*", metavar="SERVICE", help=f"Any of {', '.join(SETTINGS)}.")
    chosen = parser.parse_args(argv).services or list(SETTINGS)
    unknown = [s for s in chosen if s not in SETTINGS]
    if unknown:
        parser.error(f"unknown services {unknown}; choose from {list(SETTINGS)}")
    raise SystemExit(max(check(s) for s in chosen))


if __name__ == "__main__":
    main()
