"""The report as PDF, printed by headless Chromium (A4, the page's own print stylesheet)."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

#: Chromium's flags for a headless, offline, sandbox-free print (as in containers).
CHROMIUM_FLAGS: tuple[str, ...] = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
)


def find_chromium() -> str | None:
    """The path of a Chromium binary (``GRINDCELL_CHROMIUM``, ``chromium``, ``chromium-browser``), or None."""
    given = os.environ.get("GRINDCELL_CHROMIUM")
    return given or shutil.which("chromium") or shutil.which("chromium-browser")


def print_pdf(html: Path, pdf: Path, *, timeout_s: float = 120.0) -> None:
    """Print the HTML file ``html`` to ``pdf`` with headless Chromium, atomically (no header/footer).

    Raises
    ------
    RuntimeError
        If no Chromium is found, or it fails or writes no PDF (its last stderr lines said).
    """
    browser = find_chromium()
    if browser is None:
        raise RuntimeError("--pdf: no Chromium found (install chromium or set GRINDCELL_CHROMIUM)")
    if shutil.which(browser) is None:
        raise RuntimeError(f"--pdf: {browser} is not an executable Chromium (GRINDCELL_CHROMIUM)")
    pdf.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="grindcell-pdf-") as tmp:
        out = Path(tmp) / "report.pdf"
        run = subprocess.run(
            [
                browser, *CHROMIUM_FLAGS, f"--user-data-dir={Path(tmp) / 'profile'}",
                "--no-pdf-header-footer", f"--print-to-pdf={out}", html.resolve().as_uri(),
            ],
            capture_output=True, text=True, timeout=timeout_s,
        )  # fmt: skip
        if run.returncode != 0 or not out.is_file() or out.stat().st_size == 0:
            tail = " ".join(run.stderr.strip().splitlines()[-3:])
            raise RuntimeError(f"--pdf: Chromium did not print {html} (exit {run.returncode}): {tail}")
        fd, name = tempfile.mkstemp(dir=pdf.parent, prefix=f".{pdf.stem}.", suffix=".pdf")
        os.close(fd)
        shutil.copyfile(out, name)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(name, 0o666 & ~umask)
        os.replace(name, pdf)
