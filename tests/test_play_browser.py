"""``hrli play`` end to end in headless Chromium (Debian's ``/usr/bin/chromium``, Playwright).

A person's session is played by clicking the grid: the page must show the
robot's answer after each move, keep the unsafe cell marked, show the
robot's request once the player keeps breaking the human template (and not
before), obey the α set on the page, and the log must hold every click.
The game is the hand-written tiny gridworld of ``test_play_server.py``
(its templates follow rules stated there, so the expected feedback is known
by hand).  Set ``HRLI_UPDATE_SCREENSHOT=1`` to refresh ``docs/play-gridworld.png``
(taken on the compiled gridworld of ``domains/gridworld`` when it compiles).
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

if not Path(CHROMIUM).exists():
    pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)", allow_module_level=True)
pytest.importorskip("playwright.sync_api", reason="the playwright Python package is missing")
pytest.importorskip("uvicorn", reason="hrli play needs uvicorn")

import uvicorn  # noqa: E402
from conftest import ROOT  # noqa: E402
from playwright.sync_api import Page, sync_playwright  # noqa: E402

from hrli.runtime.play import PlaySession, build_session, create_app  # noqa: E402
from hrli.runtime.replay import replay  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_play_server import write_tiny_grid  # noqa: E402


class Served:
    """A uvicorn server in a background thread on a free port of 127.0.0.1."""

    def __init__(self, session: PlaySession, title: str) -> None:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            self.port = s.getsockname()[1]
        app = create_app(session, title=title)
        self.server = uvicorn.Server(
            uvicorn.Config(app, host="127.0.0.1", port=self.port, log_level="warning")
        )
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.url = f"http://127.0.0.1:{self.port}/"

    def __enter__(self) -> Served:
        self.thread.start()
        deadline = time.monotonic() + 20
        while not self.server.started:
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise RuntimeError("the play server did not start")
            time.sleep(0.02)
        return self

    def __exit__(self, *exc: object) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=10)


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


def wait_for_human_turn(page: Page, step: int) -> None:
    """Wait until the page shows the person's turn at ``step`` (after the robot's answer)."""
    page.wait_for_selector(f'#game[data-turn="human"][data-step="{step}"]', timeout=10_000)


def click_cell(page: Page, cell: str) -> str:
    button = page.locator(f'td[data-cell="{cell}"] button')
    action = button.get_attribute("data-action")
    assert action is not None
    button.click()
    return action


BREAKING = ("c11", "c12", "c21", "c23", "c31", "c32", "c33")  # not c13 (requested), not c22


def click_breaking(page: Page) -> str:
    """A move that breaks Π_h: remove our red block (co-live), else place one off c13."""
    buttons = [page.locator(f'td[data-cell="{c}"] button') for c in BREAKING]
    present = [b for b in buttons if b.count()]
    removes = [b for b in present if (b.get_attribute("data-action") or "").startswith("remove")]
    button = (removes or present)[0]
    action = button.get_attribute("data-action")
    assert action is not None
    button.click()
    return action


def test_play_gridworld_by_clicking(browser: Any, tmp_path: Path) -> None:
    robot_json, human_json = write_tiny_grid(tmp_path)
    logs = tmp_path / "logs"
    session = build_session(
        templates_json=robot_json, human_json=human_json,
        log_dir=str(logs), participant="browser", seed=5, alpha=0.2, robot_delay=0.1,
    )
    errors: list[str] = []
    with Served(session, "tiny") as served:
        page = browser.new_page(viewport={"width": 1100, "height": 800})
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(served.url)
        wait_for_human_turn(page, 0)
        # Before any move: the unsafe cell is marked and named, nothing is requested.
        assert "unsafe" in page.locator('td[data-cell="c22"] button').get_attribute("class")
        assert "please do not place-red c22" in page.locator("#feedback").inner_text()
        assert "please place-red c13" not in page.content()

        clicked: list[str] = []
        robot_said: list[str] = []
        requests_seen = 0
        step = 0
        # 24 moves of the person, breaking Π_h again and again: remove-red is co-live,
        # and place-red off c13 breaks the live group of place-red c13 while it can be met.
        for _ in range(24):
            clicked.append(click_breaking(page))
            step += 2
            wait_for_human_turn(page, step)
            said = page.locator("#robot-said b").inner_text()
            assert said.startswith(("place-blue", "remove-blue")), said
            robot_said.append(said)
            feedback = page.locator("#feedback").inner_text() if page.locator(
                "#feedback").count() else ""
            blue_on_c13 = page.locator('td[data-cell="c13"] .blue-circle').count() > 0
            if not blue_on_c13:
                # The live group is active and unserved: the robot asks for it.
                assert "please place-red c13" in feedback, feedback
                assert "requested" in page.locator(
                    'td[data-cell="c13"] button').get_attribute("class")
                requests_seen += 1
        assert requests_seen > 0
        assert page.locator("#feedback-mode").inner_text() == "on"

        # α = 1 on the page: the frequency (1.0) no longer exceeds it after the next move.
        page.fill("#alpha-input", "1")
        page.click("#alpha-set")
        page.wait_for_selector('#frequency:has-text("α = 1")')
        clicked.append(click_breaking(page))
        step += 2
        wait_for_human_turn(page, step)
        assert page.locator("#feedback-mode").inner_text() == "off"
        assert "please place-red" not in page.content()
        robot_said.append(page.locator("#robot-said b").inner_text())
        shot = tmp_path / "tiny.png"
        page.screenshot(path=str(shot), full_page=True)
        page.close()
    session.close()
    assert not errors, errors
    assert shot.stat().st_size > 10_000

    # The log holds every click and every answer, in order, and replays faithfully.
    (log,) = sorted(logs.glob("browser-*.jsonl"))
    lines = [json.loads(x) for x in log.read_text(encoding="utf-8").splitlines()]
    steps = lines[1:]
    assert lines[0]["participant"] == "browser" and len(steps) == step
    assert [s["action"][1:-1] for s in steps if s["mover"] == "human"] == clicked
    assert [s["action"][1:-1] for s in steps if s["mover"] == "robot"] == robot_said
    before = [[]] + [s["atoms"] for s in steps]  # the atoms where each move starts
    for s, atoms in zip(steps, before[:-1], strict=True):
        if s["mover"] != "human":
            continue
        # By the fixture's rules: remove-red is co-live; any move other than place-red c13
        # breaks the live group wherever place-red c13 is available (c13 empty, < 2 reds).
        reds = sum(a.startswith("(red ") for a in atoms)
        c13_free = "(blue c13)" not in atoms and "(red c13)" not in atoms and reds < 2
        expected = ({"co_live"} if s["action"].startswith("(remove-red") else set()) | (
            {"live_group"} if c13_free else set()
        )
        assert {v["kind"] for v in s["violations"]} == expected, s
    assert steps[-2]["alpha"] == 1.0 and steps[-2]["feedback_on"] is False
    assert replay(str(log)).ok


@pytest.mark.skipif(not os.environ.get("HRLI_UPDATE_SCREENSHOT"),
                    reason="set HRLI_UPDATE_SCREENSHOT=1 to refresh docs/play-gridworld.png")
def test_screenshot_of_the_gridworld(browser: Any, compiled_gridworld: tuple[str, str]) -> None:
    files = compiled_gridworld
    session = build_session(templates_json=files[0], human_json=files[1],
                            seed=2, alpha=0.05, robot_delay=0.05)
    with Served(session, "gridworld") as served:
        page = browser.new_page(viewport={"width": 1040, "height": 760})
        page.goto(served.url)
        step = 0
        # Play until the robot asks for something (a few moves that ignore its template).
        for _ in range(40):
            wait_for_human_turn(page, step)
            if step >= 8 and page.locator("#feedback .message").count():
                break
            page.locator(".actions button.act:not(.requested)").last.click()
            step += 2
        wait_for_human_turn(page, step)
        page.mouse.move(0, 0)
        page.screenshot(path=str(ROOT / "docs" / "play-gridworld.png"), full_page=True)
        page.close()
    session.close()
    assert shutil.which(CHROMIUM) is not None


def test_play_overcooked_kitchen_by_clicking(
    browser: Any, tmp_path: Path, compile_domain: Callable[[str, str, str], tuple[str, str]]
) -> None:
    robot_json, _ = compile_domain("overcooked", "problem-small.pddl", "task-compatible.ltl")
    logs = tmp_path / "logs"
    session = build_session(templates_json=str(robot_json), log_dir=str(logs),
                            participant="cook", seed=3, robot_delay=0.05)
    with Served(session, "overcooked") as served:
        page = browser.new_page(viewport={"width": 1100, "height": 800})
        page.goto(served.url)
        step = 0
        for _ in range(10):
            wait_for_human_turn(page, step)
            tiles = page.locator("table.kitchen button.act")
            (tiles if tiles.count() else page.locator(".actions button.act")).first.click()
            step += 2
            wait_for_human_turn(page, step)
            said = page.locator("#robot-said b").inner_text().split()
            # domain.pddl: move puts the agent on its destination (at ?a ?to)
            if said[0] == "move":
                tile = page.locator(f'td[data-tile="{said[3]}"]')
                assert tile.locator('[title="robot"]').count() == 1, said
        page.close()
    session.close()
    (log,) = sorted(logs.glob("cook-*.jsonl"))
    assert len(log.read_text(encoding="utf-8").splitlines()) == 1 + step
    assert replay(str(log)).ok
