"""``hrli play``: compile (or load) the templates, build a session, serve it with uvicorn."""

from __future__ import annotations

import json
import os
import socket
import sys
import threading
import webbrowser
from collections.abc import Callable, Sequence
from typing import IO, Any

from hrli.errors import HrliError
from hrli.runtime.play.session import PlaySession, load_document
from hrli.runtime.readings import SoupSpec
from hrli.runtime.templates import Templates, load_templates


def _read(path: str) -> str:
    try:
        with open(path, encoding="utf-8") as handle:
            return handle.read()
    except OSError as exc:
        raise HrliError(f"cannot read {path}: {exc.strerror}") from None


def _compile(domain: str, problem: str | None, task: str, objective: str) -> str:
    from hrli.driver import compile_files

    paths = [p for p in (domain, problem, task) if p is not None]  # one PDDL file may hold both
    result = compile_files(*paths, objective=objective)
    try:
        # without timings the same game gives the same bytes, so one stored copy (named by
        # its hash, session.store_templates) serves every session on it
        text = result.to_json(timings=False)
    except TypeError:
        text = result.to_json()
    return text if isinstance(text, str) else json.dumps(text, sort_keys=True)


def _task_has_human(task: str) -> bool:
    """Does the task file have a ``human:`` formula?  (Only then is there a human task to show.)"""
    for line in _read(task).splitlines():
        if line.split("#", 1)[0].strip().startswith("human:"):
            return True
    return False


def soup_spec_for(task: str | None) -> SoupSpec | None:
    """The recipes of a known Overcooked scenario (hrli.runtime.experiment), by task file."""
    if task is None:
        return None
    from hrli.runtime.experiment import scenario_for_task

    scen = scenario_for_task(task)
    return scen.soup if scen is not None else None


def build_session(
    domain: str | None,
    problem: str | None,
    task: str | None,
    *,
    templates_json: str | None = None,
    human_json: str | None = None,
    log_dir: str | None = None,
    participant: str | None = None,
    seed: int = 0,
    alpha: float = 0.05,
    robot_delay: float = 0.6,
    window: int | None = 100,
    compile_fn: Callable[[str, str | None, str, str], str] = _compile,
    progress: IO[str] | None = None,
) -> PlaySession:
    """The session of ``hrli play``: templates from ``templates_json`` or compiled from PDDL.

    Compiling also compiles the human's task (roles swapped) when the task
    file has one, so that the page can show the human's progress too.
    """
    log = progress if progress is not None else sys.stderr
    documents: dict[str, str] = {}
    if templates_json is not None:
        documents["robot"] = _read(templates_json)
        if human_json is not None:
            documents["human"] = _read(human_json)
        source: dict[str, Any] = {"templates": templates_json, "human_templates": human_json}
    else:
        if domain is None or task is None:
            raise HrliError("hrli play needs DOMAIN PROBLEM TASK, or --templates JSON")
        print("compiling the robot's task ...", file=log)
        documents["robot"] = compile_fn(domain, problem, task, "robot")
        if _task_has_human(task):
            print("compiling the human's task ...", file=log)
            documents["human"] = compile_fn(domain, problem, task, "human")
        source = {"domain": domain, "problem": problem, "task": task}
    rt: Templates
    ht: Templates | None = None
    if templates_json is not None:
        # by path, so that the file's name shows in messages and in the log header
        rt = load_templates(templates_json)
        ht = load_templates(human_json) if human_json is not None else None
    else:
        rt = load_templates(load_document(documents["robot"]))
        if "human" in documents:
            ht = load_templates(load_document(documents["human"]))
    return PlaySession(
        rt,
        ht,
        alpha=alpha,
        seed=seed,
        window=window,
        participant=participant,
        log_dir=log_dir,
        documents=documents,
        source=source,
        robot_delay=robot_delay,
        soup=soup_spec_for(task),
    )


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
    domain: str | None,
    problem: str | None,
    task: str | None,
    *,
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
    """``hrli play DOMAIN PROBLEM TASK``: serve the game on ``host:port`` until Ctrl-C.

    Returns the exit code (0).  User errors (bad files, bad options, a port
    in use) raise :class:`hrli.errors.HrliError`.
    """
    try:
        import uvicorn

        from hrli.runtime.play.app import create_app, default_hosts, server_url
    except ImportError as exc:
        raise HrliError(
            f"hrli play needs the 'play' extra ({exc.name} is missing): "
            "pip install 'hrli[play]'"
        ) from None
    if not 0 < port < 65536:
        raise HrliError(f"--port must be in 1..65535, not {port}")
    check_port(host, port)  # before compiling: a busy port should not cost a compilation
    session = build_session(
        domain, problem, task, templates_json=templates_json, human_json=human_json,
        log_dir=log_dir, participant=participant, seed=seed, alpha=alpha,
        robot_delay=robot_delay, window=window,
    )
    title = os.path.basename(os.path.dirname(os.path.abspath(domain))) if domain else (
        os.path.basename(templates_json or "game")
    )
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
