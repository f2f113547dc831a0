"""The HTTP side of the emulated controller: authentication (digest on RWS 1.0, basic on 2.0),
the session cookie, the resources the driver uses, in each version's JSON or XHTML."""

from __future__ import annotations

import base64
import hashlib
import json
import secrets
import threading
from html import escape
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any
from urllib.parse import parse_qs, urlsplit

from emulators.abb_rws.controller import Controller, Event, RapidError
from libcal.orientations import matrix_to_abb_quaternion
from services.robot_adapter.abb.rws_units import degrees_text

REALM = "validusers@robapi.abb"
TASK, MODULE, MECHUNIT = "T_ROB1", "GcServer", "ROB_1"
TRUTH = "/grindcell-simulation/truth"


class Sessions:
    """Issued digest nonces and session cookies."""

    def __init__(self) -> None:
        self.nonces: set[str] = set()
        self.tokens: set[str] = set()
        self.lock = threading.Lock()


def _md5(text: str) -> str:
    return hashlib.md5(text.encode()).hexdigest()  # RFC 2617 digest, as RWS 1.0 uses


def _digest_fields(header: str) -> dict[str, str]:
    fields = {}
    for part in header[len("Digest ") :].split(","):
        key, _, value = part.strip().partition("=")
        fields[key.strip()] = value.strip().strip('"')
    return fields


class Handler(BaseHTTPRequestHandler):
    """One connection; the server's attributes hold the controller and the dialect."""

    protocol_version = "HTTP/1.1"
    server: EmulatorServer

    def log_message(self, format: str, *args: Any) -> None:
        """Quiet: the tests read stdout for readiness and acknowledgements only."""

    # -- plumbing
    def _send(
        self, status: int, body: bytes, content_type: str, headers: dict[str, str] | None = None
    ) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        for k, v in (headers or {}).items():
            self.send_header(k, v)
        self.end_headers()
        self.wfile.write(body)

    def _json_wanted(self, query: dict[str, list[str]]) -> bool:
        if self.server.version == "rws1":
            return query.get("json") == ["1"]
        return "hal+json" in self.headers.get("Accept", "")

    def _states(
        self, items: list[dict[str, Any]], query: dict[str, list[str]], cookies: dict[str, str]
    ) -> None:
        path = urlsplit(self.path).path
        if self._json_wanted(query):
            links = {"base": {"href": f"{self.server.base}/"}, "self": {"href": path}}
            body: dict[str, Any] = (
                {"_links": links, "_embedded": {"_state": items}}
                if self.server.version == "rws1"
                else {"_links": links, "state": items}
            )
            kind = "application/json" if self.server.version == "rws1" else "application/hal+json;v=2.0"
            self._send(200, json.dumps(body).encode(), kind, cookies)
            return
        lis = "".join(
            f'<li class="{escape(i["_type"])}" title="{escape(str(i.get("_title", "")))}">'
            + "".join(
                f'<span class="{escape(k)}">{escape(str(v))}</span>' for k, v in i.items() if k[0] != "_"
            )
            + "</li>"
            for i in items
        )
        page = (
            '<?xml version="1.0" encoding="UTF-8"?><html xmlns="http://www.w3.org/1999/xhtml">'
            f'<body><div class="state"><ul>{lis}</ul></div></body></html>'
        )
        kind = "application/xhtml+xml" if self.server.version == "rws1" else "application/xhtml+xml;v=2.0"
        self._send(200, page.encode(), kind, cookies)

    def _error(self, status: int, message: str, headers: dict[str, str] | None = None) -> None:
        status_body = {"code": -1073445859 if status != 401 else -1073445865, "msg": message}
        body = (
            {"_embedded": {"status": status_body}}
            if self.server.version == "rws1"
            else {"status": status_body}
        )
        kind = "application/json" if self.server.version == "rws1" else "application/hal+json;v=2.0"
        self._send(status, json.dumps(body).encode(), kind, headers)

    # -- authentication
    def _cookies(self) -> dict[str, str]:
        jar = {}
        for part in self.headers.get("Cookie", "").split(";"):
            k, _, v = part.strip().partition("=")
            if k:
                jar[k] = v
        return jar

    def _authenticate(self) -> tuple[str | None, dict[str, str]]:
        """(session token or None when refused, the Set-Cookie headers of a new session)."""
        ctrl, sessions = self.server.controller, self.server.sessions
        if ctrl.auth_failing:
            with sessions.lock:
                sessions.tokens.clear()
            return None, {}
        token = self._cookies().get("-http-session-")
        with sessions.lock:
            if token in sessions.tokens:
                return token, {}
        header = self.headers.get("Authorization", "")
        if not self._credentials_ok(header):
            return None, {}
        token = secrets.token_hex(16)
        with sessions.lock:
            sessions.tokens.add(token)
        return token, {"Set-Cookie": f"-http-session-={token}; Path=/; HttpOnly"}

    def _credentials_ok(self, header: str) -> bool:
        user, password = self.server.user, self.server.password
        if self.server.version == "rws2":
            if not header.startswith("Basic "):
                return False
            try:
                given = base64.b64decode(header[6:]).decode()
            except ValueError:
                return False
            return secrets.compare_digest(given, f"{user}:{password}")
        if not header.startswith("Digest "):
            return False
        f = _digest_fields(header)
        with self.server.sessions.lock:
            known = f.get("nonce") in self.server.sessions.nonces
        if not known or f.get("username") != user or f.get("realm") != REALM or f.get("qop") != "auth":
            return False
        ha1 = _md5(f"{user}:{REALM}:{password}")
        ha2 = _md5(f"{self.command}:{f.get('uri', '')}")
        expected = _md5(f"{ha1}:{f['nonce']}:{f.get('nc', '')}:{f.get('cnonce', '')}:auth:{ha2}")
        return secrets.compare_digest(expected, f.get("response", ""))

    def _challenge(self) -> None:
        if self.server.version == "rws2":
            self._error(401, "unauthorized", {"WWW-Authenticate": f'Basic realm="{REALM}"'})
            return
        nonce = secrets.token_hex(16)
        with self.server.sessions.lock:
            self.server.sessions.nonces.add(nonce)
        challenge = f'Digest realm="{REALM}", qop="auth", nonce="{nonce}", opaque="{secrets.token_hex(8)}"'
        self._error(401, "unauthorized", {"WWW-Authenticate": challenge})

    # -- requests
    def handle_one_request(self) -> None:
        if self.server.controller.dropping:  # the connection drops: no answer at all
            self.close_connection = True
            self.rfile.readline(65537)
            return
        super().handle_one_request()

    def _begin(self) -> tuple[str, dict[str, list[str]], str, dict[str, str]] | None:
        length = int(self.headers.get("Content-Length") or 0)
        self._body = self.rfile.read(length).decode() if length else ""
        token, cookies = self._authenticate()
        if token is None:
            self._challenge()
            return None
        parts = urlsplit(self.path)
        return parts.path.rstrip("/"), parse_qs(parts.query), token, cookies

    def do_GET(self) -> None:
        begun = self._begin()
        if begun is None:
            return
        path, query, token, cookies = begun
        try:
            items = self._get(path, query, token)
        except RapidError as exc:
            self._error(exc.status, str(exc), cookies)
            return
        if items is None:
            self._error(404, f"no resource {path}", cookies)
            return
        self._states(items, query, cookies)

    def do_POST(self) -> None:
        begun = self._begin()
        if begun is None:
            return
        path, query, token, cookies = begun
        form = parse_qs(self._body)
        try:
            found = self._post(path, query, form, token)
        except RapidError as exc:
            self._error(exc.status, str(exc), cookies)
            return
        if not found:
            self._error(404, f"no resource {path}", cookies)
            return
        self._send(204, b"", "text/plain", cookies)

    def _get(self, path: str, query: dict[str, list[str]], token: str) -> list[dict[str, Any]] | None:
        ctrl, v1 = self.server.controller, self.server.version == "rws1"
        if path == "/rw/panel/opmode":
            return [{"_type": "pnl-opmode", "_title": "opmode", "opmode": ctrl.opmode}]
        if path == ("/rw/panel/ctrlstate" if v1 else "/rw/panel/ctrl-state"):
            return [{"_type": "pnl-ctrlstate", "_title": "ctrlstate", "ctrlstate": ctrl.ctrlstate}]
        if path == "/rw/rapid/execution":
            return [
                {
                    "_type": "rap-execution",
                    "_title": "execution",
                    "ctrlexecstate": ctrl.execution,
                    "cycle": "forever",
                }
            ]
        if path == ("/rw/mastership/rapid" if v1 else "/rw/mastership/edit"):
            state, mine = ctrl.mastership(token)
            return [{"_type": "msh-resource", "_title": "rapid" if v1 else "edit", "mastership": state,
                     "mastershipheldbyme": "TRUE" if mine else "FALSE"}]  # fmt: skip
        if path == f"/rw/motionsystem/mechunits/{MECHUNIT}/jointtarget":
            fields = {f"rax_{i + 1}": degrees_text(x) for i, x in enumerate(ctrl.robot.read().q)}
            return [{"_type": "ms-jointtarget", "_title": MECHUNIT, **fields,
                     **{f"eax_{c}": "9E+09" for c in "abcdef"}}]  # fmt: skip
        if path == f"/rw/motionsystem/mechunits/{MECHUNIT}/robtarget":
            if (query.get("tool"), query.get("wobj")) not in ((["tool0"], ["wobj0"]), (None, None)):
                raise RapidError(400, "the emulator knows tool0 and wobj0 only")
            T = ctrl.robot.read().T_B_E
            xyz = {k: repr(float(x)) for k, x in zip("xyz", T[:3, 3], strict=True)}
            quat = {
                f"q{i + 1}": repr(float(x))
                for i, x in enumerate(matrix_to_abb_quaternion(T[None, :3, :3])[0])
            }
            return [{"_type": "ms-robtargets", "_title": MECHUNIT, **xyz, **quat}]
        symbol = self._symbol(path)
        if symbol is not None:
            return [{"_type": "rap-data", "_title": symbol, "value": ctrl.read_variable(symbol)}]
        if path == "/rw/elog/0":
            return [_event(e) for e in ctrl.event_log()]
        if path == "/logout":
            with self.server.sessions.lock:
                self.server.sessions.tokens.discard(token)
            return []
        if path == TRUTH:
            truth = ctrl.robot.read().simulated_T_B_E
            assert truth is not None  # the simulated robot always has it
            return [{"_type": "grindcell-simulation-truth", "_title": "truth", "T_B_E": truth.tolist()}]
        return None

    def _symbol(self, path: str) -> str | None:
        if self.server.version == "rws1":
            prefix, suffix = f"/rw/rapid/symbol/data/RAPID/{TASK}/{MODULE}/", ""
        else:
            prefix, suffix = f"/rw/rapid/symbol/RAPID/{TASK}/{MODULE}/", "/data"
        if path.startswith(prefix) and path.endswith(suffix):
            name = path[len(prefix) : len(path) - len(suffix)]
            return name if name and "/" not in name else None
        return None

    def _post(self, path: str, query: dict[str, list[str]], form: dict[str, list[str]], token: str) -> bool:
        ctrl, v1 = self.server.controller, self.server.version == "rws1"
        action = query.get("action", [""])[0]
        if v1 and path == "/rw/mastership/rapid" and action in ("request", "release"):
            (ctrl.request_mastership if action == "request" else ctrl.release_mastership)(token)
            return True
        if not v1 and path in ("/rw/mastership/edit/request", "/rw/mastership/edit/release"):
            (ctrl.request_mastership if path.endswith("request") else ctrl.release_mastership)(token)
            return True
        symbol = self._symbol(path)
        if symbol is not None and (action == "set" or not v1):
            if "value" not in form:
                raise RapidError(400, "the body has no value")
            ctrl.write_variable(token, symbol, form["value"][0])
            return True
        return False


def _event(e: Event) -> dict[str, Any]:
    return {
        "_type": "elog-message-li",
        "_title": f"/rw/elog/0/{e.seq}",
        "msgtype": "2",
        "code": str(e.code),
        "tstamp": e.stamp.strftime("%Y-%m-%d T  %H:%M:%S"),
        "title": e.title,
        "desc": e.desc,
    }


class EmulatorServer(ThreadingHTTPServer):
    """The listening server; ``base`` is its URL (scheme, host, port)."""

    daemon_threads = True

    def __init__(
        self, address: tuple[str, int], version: str, controller: Controller, user: str, password: str
    ) -> None:
        super().__init__(address, Handler)
        self.version = version
        self.controller = controller
        self.user = user
        self.password = password
        self.sessions = Sessions()
        port = self.server_address[1]
        self.base = f"{'http' if version == 'rws1' else 'https'}://{address[0]}:{port}"
