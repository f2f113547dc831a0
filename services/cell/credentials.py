"""A local cell's bus credentials: a generated password per identity, the router's dictionary.

``cell_credentials(folder)`` makes (once; existing files are kept, as ``deploy/make-secrets.sh``
does) ``<folder>/<identity>/grindcell_password`` for every identity of the access-control policy
(:data:`services.bus.acl.POLICY`) and ``<folder>/zenoh-users.txt``, the router's
``username:password`` dictionary, all readable by the owner only. A process joins as an identity
with ``GRINDCELL_USERNAME=<identity>`` and ``GRINDCELL_SECRETS_DIR=<folder>/<identity>``
(:class:`services.bus.BusSettings` reads the password file there).
"""

from __future__ import annotations

import os
import secrets
from dataclasses import dataclass
from pathlib import Path

from services.bus.acl import POLICY

PASSWORD_FILE = "grindcell_password"
USERS_FILE = "zenoh-users.txt"


def default_folder(cell_id: str) -> Path:
    """Where ``grindcell cell up`` keeps a cell's credentials: ``$XDG_STATE_HOME/grindcell/<cell>/bus``
    (default ``~/.local/state``)."""
    state = Path(os.environ.get("XDG_STATE_HOME") or Path.home() / ".local" / "state")
    return state / "grindcell" / cell_id / "bus"


def _private(path: Path, text: str) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as out:
        out.write(text)


@dataclass(frozen=True)
class CellCredentials:
    """The credentials folder of one cell."""

    folder: Path

    @property
    def users_file(self) -> Path:
        """The router's ``username:password`` dictionary."""
        return self.folder / USERS_FILE

    def secrets_dir(self, identity: str) -> Path:
        """The folder holding ``identity``'s password file."""
        if identity not in POLICY:
            raise ValueError(f"identity: unknown {identity!r}; the policy knows {sorted(POLICY)}")
        return self.folder / identity

    def password(self, identity: str) -> str:
        """``identity``'s password."""
        return (self.secrets_dir(identity) / PASSWORD_FILE).read_text(encoding="utf-8").strip()

    def env(self, identity: str) -> dict[str, str]:
        """The variables that make a process join as ``identity``."""
        return {"GRINDCELL_USERNAME": identity, "GRINDCELL_SECRETS_DIR": str(self.secrets_dir(identity))}


def cell_credentials(folder: Path) -> CellCredentials:
    """The credentials in ``folder``, generated where missing (owner-only files)."""
    creds = CellCredentials(folder)
    folder.mkdir(parents=True, exist_ok=True, mode=0o700)
    for identity in POLICY:
        where = creds.secrets_dir(identity)
        where.mkdir(exist_ok=True, mode=0o700)
        if not (where / PASSWORD_FILE).is_file():
            _private(where / PASSWORD_FILE, secrets.token_hex(24) + "\n")
    _private(creds.users_file, "".join(f"{i}:{creds.password(i)}\n" for i in POLICY))
    return creds
