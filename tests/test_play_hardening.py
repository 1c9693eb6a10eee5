"""``hrli play`` odds and ends: Unicode digits, IPv6 addresses, a wildcard bind.

Each test is a reproducer: ``step`` of "²" gave HTTP 500 (``str.isdigit``
accepts it, ``int`` does not); ``--host ::1`` printed ``http://::1:PORT/``;
``--robot-delay nan`` was accepted; ``--host 0.0.0.0`` switched the Host
check off.
"""

from __future__ import annotations

import asyncio
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("starlette")
pytest.importorskip("httpx")

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from starlette.testclient import TestClient

from test_play_server import write_tiny_grid  # noqa: E402

from hrli.cli import main  # noqa: E402
from hrli.errors import HrliError  # noqa: E402
from hrli.runtime.play import build_session, create_app  # noqa: E402
from hrli.runtime.play.app import default_hosts, machine_names, server_url  # noqa: E402


@pytest.fixture()
def client(tmp_path: Path) -> Iterator[tuple[TestClient, str]]:
    robot_json, _ = write_tiny_grid(tmp_path)
    session = build_session(templates_json=robot_json, robot_delay=0.0)
    app = create_app(session, allowed_hosts=["testserver"])
    yield TestClient(app, raise_server_exceptions=False), app.state.play.token
    session.close()


@pytest.mark.parametrize("step", ["²", "①", "٣", "１"])
def test_unicode_digits_in_step_are_400(client: tuple[TestClient, str], step: str) -> None:
    c, token = client
    for url, fields in (("/act", {"action": "place-red c11"}), ("/robot", {})):
        r = c.post(url, data={"token": token, "step": step, **fields})
        assert r.status_code == 400, (url, step, r.status_code)
        assert "non-negative integer" in r.text


def test_a_unicode_digit_content_length_is_400(client: tuple[TestClient, str]) -> None:
    # Straight through ASGI: HTTP clients recompute Content-Length themselves.
    c, token = client
    body = f"token={token}&step=0&action=place-red+c11".encode()
    scope = {
        "type": "http",
        "asgi": {"version": "3.0"},
        "http_version": "1.1",
        "method": "POST",
        "scheme": "http",
        "path": "/act",
        "raw_path": b"/act",
        "query_string": b"",
        "root_path": "",
        "client": ("127.0.0.1", 1),
        "server": ("testserver", 80),
        "headers": [
            (b"host", b"testserver"),
            (b"content-type", b"application/x-www-form-urlencoded"),
            (b"content-length", b"\xb2"),
        ],
    }
    sent: list[dict[str, Any]] = []

    async def receive() -> dict[str, Any]:
        return {"type": "http.request", "body": body, "more_body": False}

    async def send(message: dict[str, Any]) -> None:
        sent.append(message)

    asyncio.run(c.app(scope, receive, send))
    assert sent[0]["status"] == 400


@pytest.mark.parametrize(
    ("host", "url"),
    [
        ("::1", "http://[::1]:8765/"),
        ("::", "http://[::1]:8765/"),
        ("0.0.0.0", "http://127.0.0.1:8765/"),
        ("127.0.0.1", "http://127.0.0.1:8765/"),
        ("fe80::1", "http://[fe80::1]:8765/"),
    ],
)
def test_printed_url_brackets_ipv6(host: str, url: str) -> None:
    assert server_url(host, 8765) == url


def test_ipv6_host_is_allowed_in_its_bracketed_form() -> None:
    assert "[fe80::1]" in default_hosts("fe80::1", 8765)


def test_a_wildcard_bind_keeps_the_host_check(tmp_path: Path) -> None:
    hosts = default_hosts("0.0.0.0", 8765, ["play.lab.example"])
    assert "*" not in hosts
    assert {"127.0.0.1", "localhost", "[::1]", "play.lab.example"} <= set(hosts)
    assert machine_names() <= set(hosts)
    robot_json, _ = write_tiny_grid(tmp_path)
    session = build_session(templates_json=robot_json, robot_delay=0.0)
    try:
        app = create_app(session, allowed_hosts=hosts)
        c = TestClient(app, base_url="http://play.lab.example")
        assert c.get("/").status_code == 200
        # A page of another site whose name resolves to this machine (DNS rebinding).
        assert c.get("/", headers={"host": "evil.example:8765"}).status_code == 400
        # The token is still required.
        assert c.post("/restart", data={"token": "guess"}).status_code == 403
    finally:
        session.close()


def test_robot_delay_nan_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    robot_json, _ = write_tiny_grid(tmp_path)
    with pytest.raises(SystemExit) as info:
        main(["play", "--templates", robot_json, "--robot-delay", "nan", "--no-browser"])
    assert info.value.code == 2
    assert "--robot-delay: must be a finite number" in capsys.readouterr().err
    for bad in (float("nan"), float("inf"), -1.0):
        with pytest.raises(HrliError, match="robot's delay"):
            build_session(templates_json=robot_json, robot_delay=bad)
