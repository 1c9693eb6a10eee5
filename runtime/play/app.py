"""The Starlette application of ``hrli play``: a handful of routes around one :class:`PlaySession`.

Routes (all answers are HTML or JSON; never a traceback):

========================  =====================================================
``GET  /``                the page
``GET  /fragment``        only ``<main id="game">`` (the part that changes)
``GET  /state``           the game as JSON (:meth:`PlaySession.snapshot`)
``POST /act``             the person's move: ``action``, ``step``, ``token``
``POST /robot``           the robot's move: ``step``, ``token``
``POST /alpha``           set α: ``alpha``, ``token``
``POST /restart``         a new game: ``token``
``GET  /static/play.js``  the page's script; ``/static/play.css`` its style
========================  =====================================================

A POST answers with the new fragment when the request carries the header
``X-Hrli-Fragment`` (the script does), and otherwise with a redirect to
``/`` (plain forms work without JavaScript).  Bodies are
``application/x-www-form-urlencoded`` or a JSON object of at most
:data:`MAX_BODY` bytes; anything else is a 400.  ``step`` guards against a
stale page or a double click (409 when the game has moved on).  ``token`` is
a random value put in every form of the page, so that another web page the
person has open cannot post moves to this server (403 when it is wrong).
The ``Host`` header must name this server (defence against DNS rebinding).
"""

from __future__ import annotations

import json
import math
import secrets
import socket
import sys
from collections.abc import Sequence
from importlib import resources
from typing import Any
from urllib.parse import parse_qsl

from starlette.applications import Starlette
from starlette.exceptions import HTTPException
from starlette.middleware import Middleware
from starlette.middleware.trustedhost import TrustedHostMiddleware
from starlette.requests import Request
from starlette.responses import (
    HTMLResponse,
    JSONResponse,
    PlainTextResponse,
    RedirectResponse,
    Response,
)
from starlette.routing import Route

from hrli.errors import HrliError
from hrli.runtime.play.session import PlayError, PlaySession
from hrli.runtime.play.views import View, detect_view, fragment, page

MAX_BODY = 4096
MAX_FIELDS = 8
SECURITY_HEADERS = {
    "Content-Security-Policy": "default-src 'self'; style-src 'self'; script-src 'self'; "
    "img-src 'self' data:; frame-ancestors 'none'; form-action 'self'",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-store",
}


def _static(name: str) -> str:
    static = resources.files("hrli.runtime.play").joinpath("static")
    return static.joinpath(name).read_text(encoding="utf-8")


class BadRequest(Exception):
    """A request the game refuses (bad token, stale step, unknown action); answered with ``status``.
    """

    def __init__(self, message: str, status: int = 400) -> None:
        super().__init__(message)
        self.status = status


async def read_fields(request: Request, allowed: set[str]) -> dict[str, str]:
    """The body's fields: urlencoded or a JSON object, small, no duplicates, known names."""
    length = request.headers.get("content-length")
    if length is not None and (not _decimal(length) or int(length) > MAX_BODY):
        raise BadRequest("request body too large or malformed Content-Length")
    body = b""
    async for chunk in request.stream():
        body += chunk
        if len(body) > MAX_BODY:
            raise BadRequest("request body too large")
    ctype = request.headers.get("content-type", "").split(";", 1)[0].strip().lower()
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError:
        raise BadRequest("request body is not UTF-8") from None
    pairs: list[tuple[str, str]]
    if ctype == "application/x-www-form-urlencoded" or (ctype == "" and not text):
        try:
            pairs = parse_qsl(
                text, keep_blank_values=True, strict_parsing=bool(text),
                max_num_fields=MAX_FIELDS,
            )
        except ValueError:
            raise BadRequest("malformed form data") from None
    elif ctype == "application/json":
        try:
            doc = json.loads(text)
        except json.JSONDecodeError:
            raise BadRequest("malformed JSON") from None
        if not isinstance(doc, dict) or len(doc) > MAX_FIELDS:
            raise BadRequest("the JSON body must be an object of a few fields")
        pairs = []
        for k, v in doc.items():
            if isinstance(v, bool) or not isinstance(v, (str, int, float)):
                raise BadRequest(f"field {k!r} must be a string or a number")
            pairs.append((k, str(v)))
    else:
        raise BadRequest("expected application/x-www-form-urlencoded or application/json")
    fields: dict[str, str] = {}
    for k, v in pairs:
        if k not in allowed:
            raise BadRequest(f"unknown field {k!r}")
        if k in fields:
            raise BadRequest(f"field {k!r} given twice")
        if len(v) > 200:
            raise BadRequest(f"field {k!r} is too long")
        fields[k] = v
    return fields


def _decimal(text: str) -> bool:
    """ASCII digits only: ``str.isdigit`` also accepts "²" and "①", which ``int`` refuses."""
    return text.isascii() and text.isdigit()


def _int_field(fields: dict[str, str], name: str, required: bool = True) -> int | None:
    raw = fields.get(name)
    if raw is None:
        if required:
            raise BadRequest(f"missing field {name!r}")
        return None
    if not _decimal(raw) or len(raw) > 9:
        raise BadRequest(f"field {name!r} must be a non-negative integer")
    return int(raw)


class PlayApp:
    """The routes, bound to one session (one person, one game at a time)."""

    def __init__(self, session: PlaySession, title: str, view: View | None = None) -> None:
        self.session = session
        self.view = view if view is not None else detect_view(session.t)
        self.title = title
        self.token = secrets.token_urlsafe(18)
        self.js = _static("play.js")
        self.css = _static("play.css")

    def _check_token(self, fields: dict[str, str]) -> None:
        token = fields.get("token")
        if token is None:
            raise BadRequest("missing field 'token'")
        if not secrets.compare_digest(token.encode(), self.token.encode()):
            raise BadRequest("wrong token: reload the page", 403)

    def _answer(self, request: Request) -> Response:
        if "x-hrli-fragment" in request.headers:
            return HTMLResponse(fragment(self.session, self.view, self.token))
        return RedirectResponse("/", status_code=303)

    # ------------------------------------------------------------ GET
    async def index(self, request: Request) -> Response:
        """``GET /``: the whole page."""
        return HTMLResponse(page(self.session, self.view, self.token, self.title))

    async def fragment(self, request: Request) -> Response:
        """``GET /fragment``: the game part of the page, for the script to swap in."""
        return HTMLResponse(fragment(self.session, self.view, self.token))

    async def state(self, request: Request) -> Response:
        """``GET /state``: the session as JSON."""
        return JSONResponse(self.session.snapshot())

    async def script(self, request: Request) -> Response:
        """``GET /static/play.js``: the page's script."""
        return Response(self.js, media_type="text/javascript; charset=utf-8")

    async def style(self, request: Request) -> Response:
        """``GET /static/play.css``: the page's style sheet."""
        return Response(self.css, media_type="text/css; charset=utf-8")

    async def favicon(self, request: Request) -> Response:
        """``GET /favicon.ico``: no icon."""
        return Response(status_code=204)

    # ------------------------------------------------------------ POST
    async def act(self, request: Request) -> Response:
        """``POST /act``: the person's move."""
        fields = await read_fields(request, {"token", "step", "action"})
        self._check_token(fields)
        step = _int_field(fields, "step")
        action = fields.get("action")
        if not action or not action.strip():
            raise BadRequest("missing field 'action'")
        self.session.human_move(action, step)
        return self._answer(request)

    async def robot(self, request: Request) -> Response:
        """``POST /robot``: let the robot move."""
        fields = await read_fields(request, {"token", "step"})
        self._check_token(fields)
        self.session.robot_move(_int_field(fields, "step"))
        return self._answer(request)

    async def alpha(self, request: Request) -> Response:
        """``POST /alpha``: change the feedback threshold α."""
        fields = await read_fields(request, {"token", "alpha"})
        self._check_token(fields)
        raw = fields.get("alpha")
        if raw is None:
            raise BadRequest("missing field 'alpha'")
        try:
            value = float(raw)
        except ValueError:
            raise BadRequest("alpha must be a number in [0, 1]") from None
        if not math.isfinite(value) or not 0.0 <= value <= 1.0:
            raise BadRequest("alpha must be a number in [0, 1]")
        self.session.set_alpha(value)
        return self._answer(request)

    async def restart(self, request: Request) -> Response:
        """``POST /restart``: a new game (and a new log)."""
        fields = await read_fields(request, {"token"})
        self._check_token(fields)
        self.session.restart()
        return self._answer(request)


async def _bad_request(request: Request, exc: Exception) -> Response:
    status = getattr(exc, "status", 400)
    return PlainTextResponse(str(exc), status_code=status, headers=SECURITY_HEADERS)


async def _http_error(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, HTTPException)
    return PlainTextResponse(str(exc.detail), status_code=exc.status_code, headers=SECURITY_HEADERS)


async def _internal(request: Request, exc: Exception) -> Response:
    # The page never shows a traceback; the terminal that runs the server gets the message.
    print(f"hrli play: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
    return PlainTextResponse("internal error (see the server's terminal)", status_code=500)


class _Headers:
    """Pure-ASGI middleware adding the security headers to every response."""

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def send_with_headers(message: Any) -> None:
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", []))
                present = {k.lower() for k, _ in headers}
                for k, v in SECURITY_HEADERS.items():
                    if k.lower().encode() not in present:
                        headers.append((k.lower().encode(), v.encode()))
                message["headers"] = headers
            await send(message)

        await self.app(scope, receive, send_with_headers)


_WILDCARDS = ("0.0.0.0", "::", "")
_LOOPBACK = ("127.0.0.1", "localhost", "[::1]")


def _host_name(host: str) -> str:
    """``host`` as it appears in a URL or a Host header (IPv6 literals in brackets)."""
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


def server_url(host: str, port: int) -> str:
    """The address to open: a wildcard bind is reached through the loopback."""
    if host in _WILDCARDS:
        host = "::1" if host == "::" else "127.0.0.1"
    return f"http://{_host_name(host)}:{port}/"


def machine_names() -> set[str]:
    """This machine's host names and addresses, as a browser on the network names it."""
    names: set[str] = set()
    try:
        hostname = socket.gethostname()
        names |= {hostname, socket.getfqdn()}
        for info in socket.getaddrinfo(hostname, None):
            names.add(_host_name(str(info[4][0])))
    except OSError:
        pass
    for family, probe in ((socket.AF_INET, "192.0.2.1"), (socket.AF_INET6, "2001:db8::1")):
        # The address of the default route: connecting a UDP socket sends nothing.
        try:
            with socket.socket(family, socket.SOCK_DGRAM) as sock:
                sock.connect((probe, 9))
                names.add(_host_name(str(sock.getsockname()[0])))
        except OSError:
            pass
    return {n.lower() for n in names if n}


def default_hosts(host: str, port: int, allow: Sequence[str] = ()) -> list[str]:
    """The names the Host header may carry (a defence against DNS rebinding).

    Always the loopback names and ``host``; for a wildcard bind (``0.0.0.0``,
    ``::``) also this machine's names and addresses, since a browser elsewhere
    on the network uses one of those.  ``allow`` adds names (``--allow-host``),
    e.g. a DNS alias or a reverse proxy's name.  The check is never switched
    off: a page from another site that resolves its own name to this machine
    still cannot drive the game (and would also lack the per-server token).
    """
    names = set(_LOOPBACK) | {_host_name(host).lower()} | {_host_name(a).lower() for a in allow}
    if host in _WILDCARDS:
        names |= machine_names()
        names.discard("")
    return sorted(names)


def create_app(
    session: PlaySession,
    *,
    title: str = "game",
    allowed_hosts: list[str] | None = None,
    view: View | None = None,
) -> Starlette:
    """The ASGI app serving ``session``.

    ``allowed_hosts`` are the names the Host header may carry (default: loopback only).
    """
    play = PlayApp(session, title, view)
    routes = [
        Route("/", play.index, methods=["GET"]),
        Route("/fragment", play.fragment, methods=["GET"]),
        Route("/state", play.state, methods=["GET"]),
        Route("/static/play.js", play.script, methods=["GET"]),
        Route("/static/play.css", play.style, methods=["GET"]),
        Route("/favicon.ico", play.favicon, methods=["GET"]),
        Route("/act", play.act, methods=["POST"]),
        Route("/robot", play.robot, methods=["POST"]),
        Route("/alpha", play.alpha, methods=["POST"]),
        Route("/restart", play.restart, methods=["POST"]),
    ]
    hosts = allowed_hosts if allowed_hosts is not None else default_hosts("127.0.0.1", 0)
    app = Starlette(
        routes=routes,
        middleware=[
            Middleware(TrustedHostMiddleware, allowed_hosts=hosts),
            Middleware(_Headers),
        ],
        exception_handlers={
            BadRequest: _bad_request,
            PlayError: _bad_request,
            HrliError: _bad_request,
            HTTPException: _http_error,
            Exception: _internal,
        },
    )
    app.state.play = play
    return app
