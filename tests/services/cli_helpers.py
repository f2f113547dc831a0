"""Helpers of the services tests: running ``grindcell`` in-process, the files of a calibrated run."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from typer.testing import CliRunner

from services.cli.main import app

runner = CliRunner()


def run_cli(*args: str | Path | float) -> tuple[int, str, str]:
    """``grindcell args…`` in-process: exit code, stdout, stderr."""
    result = runner.invoke(app, [str(a) for a in args])
    return result.exit_code, result.stdout, result.stderr


@dataclass(frozen=True)
class RunFiles:
    """A small simulated run on disk, calibrated, and verified (accepted)."""

    dataset: Path
    holdout: Path
    result: Path
    verified: Path


def tree(root: Path) -> dict[str, bytes]:
    """Every file below ``root`` (relative path → bytes): a snapshot to compare before/after."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}
