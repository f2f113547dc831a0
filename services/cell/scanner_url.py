"""``grindcell cell up --scanner URL``: the scanner adapter's settings from one URL.

* ``simulated://`` — the simulated area scanner (the default);
* ``replay:///FOLDER`` — replay the clouds of a folder;
* ``export-folder:///FOLDER?timeout_s=2`` — the vendor software's export folder (one file per trigger);
* ``profiles://HOST:PORT?latency_ms=…&sweep_s=…&max_delay_ms=…`` — a line profiler swept by the
  robot, the EGM stream received on ``HOST:PORT`` (UDP); without ``latency_ms`` the latency is
  estimated from every sweep.
"""

from __future__ import annotations

from urllib.parse import parse_qsl, urlsplit

_QUERY = {
    "export-folder": {"timeout_s": "GRINDCELL_SCANNER_EXPORT_TIMEOUT_S"},
    "profiles": {
        "sweep_s": "GRINDCELL_SCANNER_SWEEP_S",
        "latency_ms": "GRINDCELL_SCANNER_LATENCY_S",
        "max_delay_ms": "GRINDCELL_SCANNER_EGM_MAX_DELAY_S",
    },
}


def _number(url: str, key: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"--scanner {url}: {key}: expected a number, got {text!r}") from None
    if key != "latency_ms" and not value > 0:
        raise ValueError(f"--scanner {url}: {key}: expected a positive number, got {text}")
    return value


def scanner_env(url: str) -> dict[str, str]:
    """The ``GRINDCELL_SCANNER_*`` variables of a ``--scanner`` URL.

    Raises
    ------
    ValueError
        One line naming the URL and the problem: an unknown scheme, a missing folder, host or
        port, an unknown or non-numeric query parameter.
    """
    parts = urlsplit(url)
    scheme = parts.scheme
    if scheme == "simulated":
        return {"GRINDCELL_SCANNER_MODE": "simulated"}
    if scheme in ("replay", "export-folder"):
        if not parts.path or parts.netloc:
            raise ValueError(f"--scanner {url}: expected {scheme}:///ABSOLUTE/FOLDER")
        env = {"GRINDCELL_SCANNER_MODE": scheme}
        env["GRINDCELL_SCANNER_REPLAY_DIR" if scheme == "replay" else "GRINDCELL_SCANNER_EXPORT_DIR"] = (
            parts.path
        )
    elif scheme == "profiles":
        try:
            port = parts.port
        except ValueError as exc:
            raise ValueError(f"--scanner {url}: {exc}") from None
        if not parts.hostname or port is None:
            raise ValueError(f"--scanner {url}: expected profiles://HOST:PORT (the EGM receiver's UDP port)")
        env = {
            "GRINDCELL_SCANNER_MODE": "profiles",
            "GRINDCELL_SCANNER_EGM_HOST": parts.hostname,
            "GRINDCELL_SCANNER_EGM_PORT": str(port),
        }
    else:
        raise ValueError(
            f"--scanner {url}: unknown scheme {scheme!r}; use simulated://, replay:///FOLDER, "
            "export-folder:///FOLDER or profiles://HOST:PORT"
        )
    allowed = _QUERY.get(scheme, {})
    for key, text in parse_qsl(parts.query, keep_blank_values=True):
        if key not in allowed:
            known = ", ".join(allowed) or "none"
            raise ValueError(f"--scanner {url}: unknown parameter {key!r} (known: {known})")
        value = _number(url, key, text)
        env[allowed[key]] = str(value / 1e3 if key.endswith("_ms") else value)
    return env
