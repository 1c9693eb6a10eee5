"""``hrli play``: build a session on compiled templates and serve it with uvicorn.

The runtime reads only templates: ``hrli play DOMAIN PROBLEM TASK`` is
compiled by the command line (through hrli's driver, both objectives from
one grounding) and handed over as loaded :class:`Templates` with their JSON
texts; ``--templates`` files are read here.
"""

from __future__ import annotations

import os
import socket
import sys
import threading
import webbrowser
from collections.abc import Mapping, Sequence
from typing import Any

from hrli.errors import HrliError
from hrli.runtime.play.session import PlaySession
from hrli.runtime.templates import Templates, load_templates


def _read(path: str) -> str:
    try:
        with open(path, encoding="utf-8") as handle:
            return handle.read()
    except OSError as exc:
        raise HrliError(f"cannot read {path}: {exc.strerror}") from None


def build_session(
    robot: Templates | None = None,
    human: Templates | None = None,
    *,
    templates_json: str | None = None,
    human_json: str | None = None,
    documents: Mapping[str, str] | None = None,
    source: Mapping[str, Any] | None = None,
    log_dir: str | None = None,
    participant: str | None = None,
    seed: int = 0,
    alpha: float = 0.05,
    robot_delay: float = 0.6,
    window: int | None = 100,
) -> PlaySession:
    """The session of ``hrli play``: on loaded templates, or on ``templates_json`` files.

    ``documents`` are the JSON texts of loaded templates (kept beside the
    logs, so that a log replays on exactly its game); ``source`` what they
    were compiled from (the log header's ``source``).  Delivered soups are
    read from ``(delivered oK)`` atoms and judged by each task's goals.
    """
    docs: dict[str, str] = dict(documents or {})
    if robot is None:
        if templates_json is None:
            raise HrliError("hrli play needs DOMAIN PROBLEM TASK, or --templates JSON")
        docs["robot"] = _read(templates_json)
        if human_json is not None:
            docs["human"] = _read(human_json)
        # by path, so that the file's name shows in messages and in the log header
        robot = load_templates(templates_json)
        human = load_templates(human_json) if human_json is not None else None
        source = {"templates": templates_json, "human_templates": human_json}
    return PlaySession(
        robot,
        human,
        alpha=alpha,
        seed=seed,
        window=window,
        participant=participant,
        log_dir=log_dir,
        documents=docs,
        source=source,
        robot_delay=robot_delay,
    )


def check_play_address(host: str, port: int) -> None:
    """A port in 1..65535 that can be bound (the CLI checks before compiling: a busy port
    should not cost a compilation)."""
    if not 0 < port < 65536:
        raise HrliError(f"--port must be in 1..65535, not {port}")
    check_port(host, port)


def check_port(host: str, port: int) -> None:
    """Fail early, as a user error, when ``host:port`` cannot be bound (uvicorn would exit)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind((host, port))
        except OSError as exc:
            raise HrliError(
                f"cannot serve on {host}:{port}: {exc.strerror} (try another --port)"
            ) from None


def main_play(
    robot: Templates | None = None,
    human: Templates | None = None,
    *,
    documents: Mapping[str, str] | None = None,
    source: Mapping[str, Any] | None = None,
    title: str | None = None,
    port: int = 8765,
    host: str = "127.0.0.1",
    open_browser: bool = True,
    log_dir: str | None = None,
    participant: str | None = None,
    seed: int = 0,
    alpha: float = 0.05,
    robot_delay: float = 0.6,
    templates_json: str | None = None,
    human_json: str | None = None,
    window: int | None = 100,
    allow_hosts: Sequence[str] = (),
) -> int:
    """``hrli play``: serve the game on ``host:port`` until Ctrl-C.

    The templates are loaded ones (``robot``, ``human`` with their
    ``documents``) or files (``templates_json``, ``human_json``).  Returns
    the exit code (0).  User errors (bad files, bad options, a port in use)
    raise :class:`hrli.errors.HrliError`.
    """
    try:
        import uvicorn

        from hrli.runtime.play.app import create_app, default_hosts, server_url
    except ImportError as exc:
        raise HrliError(
            f"hrli play needs the 'play' extra ({exc.name} is missing): "
            "pip install 'hrli[play]'"
        ) from None
    check_play_address(host, port)
    session = build_session(
        robot, human, templates_json=templates_json, human_json=human_json,
        documents=documents, source=source, log_dir=log_dir, participant=participant,
        seed=seed, alpha=alpha, robot_delay=robot_delay, window=window,
    )
    title = title or os.path.basename(templates_json or "game")
    app = create_app(session, title=title, allowed_hosts=default_hosts(host, port, allow_hosts))
    config = uvicorn.Config(app, host=host, port=port, log_level="warning", access_log=False)
    server = uvicorn.Server(config)
    url = server_url(host, port)
    print(f"hrli play: serving {title} on {url} (Ctrl-C to stop)", file=sys.stderr)
    if log_dir is not None:
        print(f"hrli play: logging to {os.path.abspath(log_dir)}", file=sys.stderr)
    if open_browser:
        def _open() -> None:
            for _ in range(100):  # wait (≤ 10 s) until the socket is bound
                if server.started:
                    webbrowser.open(url)
                    return
                threading.Event().wait(0.1)

        threading.Thread(target=_open, daemon=True).start()
    try:
        server.run()
    finally:
        session.close()
    if not server.started:
        raise HrliError(f"could not serve on {host}:{port} (is the port in use?)")
    return 0
