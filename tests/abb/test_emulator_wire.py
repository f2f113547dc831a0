"""The emulated controllers on the wire, seen by a plain HTTP client: the auth scheme, the session
cookie and the response formats of each RWS version."""

from __future__ import annotations

import ssl
from collections.abc import Iterator

import httpx
import pytest

from services.cell.rws_emulator import RwsEmulator

ENV = {"GRINDCELL_ROBOT_TIME_SCALE": "0"}


@pytest.fixture(scope="module")
def rws1() -> Iterator[RwsEmulator]:
    with RwsEmulator("rws1", ENV) as emu:
        yield emu


@pytest.fixture(scope="module")
def rws2() -> Iterator[RwsEmulator]:
    with RwsEmulator("rws2", ENV) as emu:
        yield emu


def _base(emu: RwsEmulator) -> str:
    scheme = "http" if emu.version == "rws1" else "https"
    return f"{scheme}://{emu.url.split('://')[1]}"


def test_rws1_digest_challenge_then_session_cookie(rws1: RwsEmulator) -> None:
    with httpx.Client(base_url=_base(rws1), timeout=2.0) as plain:
        first = plain.get("rw/panel/opmode", params={"json": "1"})
        assert first.status_code == 401
        challenge = first.headers["www-authenticate"]
        assert challenge.startswith("Digest ") and 'realm="validusers@robapi.abb"' in challenge
        assert 'qop="auth"' in challenge
    auth = httpx.DigestAuth("Default User", "robotics")
    with httpx.Client(base_url=_base(rws1), timeout=2.0, auth=auth) as client:
        ok = client.get("rw/panel/opmode", params={"json": "1"})
        assert ok.status_code == 200 and ok.headers["content-type"] == "application/json"
        assert ok.json()["_embedded"]["_state"][0] == {
            "_type": "pnl-opmode",
            "_title": "opmode",
            "opmode": "AUTO",
        }
        session = client.cookies["-http-session-"]
    # the cookie alone carries the session: no Authorization header needed any more
    with httpx.Client(base_url=_base(rws1), timeout=2.0, cookies={"-http-session-": session}) as cookie_only:
        assert cookie_only.get("rw/rapid/execution", params={"json": "1"}).status_code == 200


def test_rws1_answers_xhtml_unless_json_is_asked_for(rws1: RwsEmulator) -> None:
    auth = httpx.DigestAuth("Default User", "robotics")
    with httpx.Client(base_url=_base(rws1), timeout=2.0, auth=auth) as client:
        page = client.get("rw/panel/opmode")
    assert page.headers["content-type"] == "application/xhtml+xml"
    assert '<li class="pnl-opmode" title="opmode"><span class="opmode">AUTO</span></li>' in page.text


def test_rws1_wrong_password_and_rws2_paths_are_refused(rws1: RwsEmulator) -> None:
    with httpx.Client(base_url=_base(rws1), timeout=2.0, auth=httpx.DigestAuth("Default User", "x")) as bad:
        assert bad.get("rw/panel/opmode", params={"json": "1"}).status_code == 401
    auth = httpx.DigestAuth("Default User", "robotics")
    with httpx.Client(base_url=_base(rws1), timeout=2.0, auth=auth) as client:
        missing = client.get("rw/panel/ctrl-state", params={"json": "1"})  # the RWS 2.0 spelling
    assert missing.status_code == 404
    assert missing.json()["_embedded"]["status"]["msg"] == "no resource /rw/panel/ctrl-state"


def test_rws2_https_with_its_certificate_basic_auth_and_hal_json(rws2: RwsEmulator) -> None:
    assert rws2.ca is not None
    tls = ssl.create_default_context(cafile=str(rws2.ca))
    headers = {"Accept": "application/hal+json;v=2.0"}
    with httpx.Client(base_url=_base(rws2), timeout=2.0, verify=tls, headers=headers) as plain:
        denied = plain.get("rw/panel/ctrl-state")
        assert denied.status_code == 401 and denied.headers["www-authenticate"].startswith("Basic ")
    auth = httpx.BasicAuth("Default User", "robotics")
    with httpx.Client(base_url=_base(rws2), timeout=2.0, verify=tls, headers=headers, auth=auth) as client:
        ok = client.get("rw/panel/ctrl-state")
        assert ok.headers["content-type"] == "application/hal+json;v=2.0"
        assert ok.json()["state"][0]["ctrlstate"] == "motoron"
        assert client.get("rw/panel/ctrlstate").status_code == 404  # the RWS 1.0 spelling
        xhtml = client.get("rw/panel/opmode", headers={"Accept": "application/xhtml+xml;v=2.0"})
        assert xhtml.headers["content-type"] == "application/xhtml+xml;v=2.0"
    with pytest.raises(httpx.ConnectError, match="CERTIFICATE_VERIFY_FAILED"):
        httpx.get(_base(rws2) + "/rw/panel/opmode", timeout=2.0)  # not a publicly trusted certificate


def test_writes_need_the_mastership(rws2: RwsEmulator) -> None:
    assert rws2.ca is not None
    tls = ssl.create_default_context(cafile=str(rws2.ca))
    auth = httpx.BasicAuth("Default User", "robotics")
    form = {"Content-Type": "application/x-www-form-urlencoded;v=2.0", "Accept": "application/hal+json;v=2.0"}
    path = "rw/rapid/symbol/RAPID/T_ROB1/GcServer/gc_request/data"
    with httpx.Client(base_url=_base(rws2), timeout=2.0, verify=tls, auth=auth, headers=form) as client:
        refused = client.post(path, data={"value": "0"})
        assert refused.status_code == 403
        assert refused.json()["status"]["msg"] == "the client does not hold the mastership"
        assert client.post("rw/mastership/edit/request").status_code == 204
        assert client.post(path, data={"value": "not a num"}).status_code == 400
        assert client.post(path, data={"value": "0"}).status_code == 204
        assert client.post("rw/mastership/edit/release").status_code == 204
