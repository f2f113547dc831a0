"""The attack suite's tally: every hostile test records what it tried and what came back, and the
session ends with one summary line per figure the trust issue asks for (inputs tried, 5xx, lost
jobs, forgeries accepted, worst event-loop stall). The tests assert their own outcomes; the tally
only reports them."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import asdict, dataclass
from typing import Any

import pytest
from http_served import Served, serve

from services.cell.ports import free_port


@dataclass
class AttackTally:
    """Counts accumulated across the attack suite (one instance per session)."""

    inputs_tried: int = 0
    server_errors: int = 0
    lost_jobs: int = 0
    forgeries_tried: int = 0
    forgeries_accepted: int = 0
    worst_stall_ms: float = 0.0

    def tried(self, n: int = 1, *, server_errors: int = 0) -> None:
        """Record ``n`` hostile inputs of which ``server_errors`` were answered with a 5xx."""
        self.inputs_tried += n
        self.server_errors += server_errors

    def forged(self, n: int = 1, *, accepted: int = 0) -> None:
        """Record ``n`` forged messages of which ``accepted`` changed stored state."""
        self.forgeries_tried += n
        self.forgeries_accepted += accepted

    def lost(self, n: int) -> None:
        """Record ``n`` submitted jobs that were neither finished nor failed with a reason."""
        self.lost_jobs += n

    def stall(self, ms: float) -> None:
        """Record one measured event-loop stall, in milliseconds."""
        self.worst_stall_ms = max(self.worst_stall_ms, ms)

    def merge(self, other: dict[str, Any]) -> None:
        """Add another process's tally (a pytest-xdist worker's, as :func:`asdict` gave it)."""
        for name, value in other.items():
            setattr(
                self,
                name,
                max(getattr(self, name), value) if name == "worst_stall_ms" else getattr(self, name) + value,
            )


_TALLY = AttackTally()


@pytest.fixture(scope="session")
def attack_tally() -> Iterator[AttackTally]:
    """The session's tally, shared by every attack test."""
    yield _TALLY


@pytest.fixture(scope="session")
def gateway(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Served]:
    """One child gateway (:mod:`http_served`) for every HTTP attack: a start costs seconds."""
    yield from serve(tmp_path_factory.mktemp("http"), free_port())


def pytest_sessionfinish(session: pytest.Session) -> None:
    # Under pytest-xdist each worker counts its own tests; the controller prints the sum.
    workeroutput = getattr(session.config, "workeroutput", None)
    if workeroutput is not None:
        workeroutput["attack_tally"] = asdict(_TALLY)


def pytest_testnodedown(node: Any, error: object) -> None:
    """pytest-xdist's hook on the controller: a worker finished; add its tally."""
    _TALLY.merge(getattr(node, "workeroutput", {}).get("attack_tally", {}))


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    if _TALLY.inputs_tried == 0 and _TALLY.forgeries_tried == 0:
        return
    terminalreporter.write_sep("-", "attack suite")
    terminalreporter.write_line(
        f"inputs tried {_TALLY.inputs_tried}, 5xx {_TALLY.server_errors}, lost jobs {_TALLY.lost_jobs}, "
        f"forgeries tried {_TALLY.forgeries_tried}, accepted {_TALLY.forgeries_accepted}, "
        f"worst event-loop stall {_TALLY.worst_stall_ms:.1f} ms"
    )
