"""The Spot child process: its clock counts translation only, and it never
outlives hrli, however hrli ends (an error, Ctrl-C, SIGTERM, SIGHUP, SIGKILL).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from row_grid import mixed_supply_domain, row_gridworld

pytest.importorskip("spot")

import hrli.compiler.ground  # noqa: E402
from hrli.compiler import automaton  # noqa: E402
from hrli.driver import compile_files  # noqa: E402
from hrli.errors import HrliError, LimitExceeded  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
GRID = ROOT / "domains" / "gridworld"
FILES = [str(GRID / "domain.pddl"), str(GRID / "problem.pddl"), str(GRID / "task.ltl")]


def test_the_time_limit_does_not_count_grounding(monkeypatch: pytest.MonkeyPatch) -> None:
    # Translating G F (adj & major) takes milliseconds; grounding is made to
    # take 1.5 s.  With a 1 s limit the run must succeed: before, the clock
    # started before grounding and this failed every time.
    real = hrli.compiler.ground.build_state_graph

    def slow(*args: Any, **kwargs: Any) -> Any:
        time.sleep(1.5)
        return real(*args, **kwargs)

    monkeypatch.setattr(hrli.compiler.ground, "build_state_graph", slow)
    result = compile_files(*FILES, ltl_timeout=1.0, progress=False)
    assert result.automaton.n_states == 1
    assert not automaton._LIVE


def test_an_error_while_grounding_kills_the_child(monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[subprocess.Popen[str]] = []

    def fail(*_args: Any, **_kwargs: Any) -> Any:
        seen.extend(automaton._LIVE)
        raise LimitExceeded("state limit reached")

    monkeypatch.setattr(hrli.compiler.ground, "build_state_graph", fail)
    with pytest.raises(LimitExceeded):
        compile_files(*FILES, progress=False)
    assert len(seen) == 1 and seen[0].returncode is not None
    assert not automaton._LIVE


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -1.0, 0.0])
def test_a_time_limit_that_is_not_a_positive_number_is_refused(bad: float) -> None:
    with pytest.raises(HrliError, match="positive number of seconds"):
        compile_files(*FILES, ltl_timeout=bad)


@pytest.mark.parametrize("value", ["nan", "inf", "-1", "0"])
def test_ltl_timeout_option_is_checked(value: str, capsys: pytest.CaptureFixture[str]) -> None:
    from hrli.cli import main

    with pytest.raises(SystemExit) as info:
        main(["compile", *FILES, "--ltl-timeout", value])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "--ltl-timeout: must be a finite number of seconds" in err and "Traceback" not in err


# -- signals, on Linux (where /proc tells who the child is) -----------------------------

def _children(pid: int) -> list[int]:
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(entry))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize(
    ("name", "code"), [("SIGTERM", 143), ("SIGHUP", 129), ("SIGINT", 130), ("SIGKILL", -9)]
)
def test_the_child_dies_with_hrli(name: str, code: int, tmp_path: Path) -> None:
    # A 50-cell row with the supply rule over two predicates grounds for
    # seconds (50³ assignments expanded), long enough to signal hrli
    # mid-grounding with Spot's child alive.
    problem, task = row_gridworld(tmp_path, 50)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "hrli",
            "compile",
            mixed_supply_domain(tmp_path),
            str(problem),
            str(task),
            "--max-states",
            "1000",
            "-o",
            str(tmp_path / "out.json"),
        ],
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    try:
        kids: list[int] = []
        deadline = time.monotonic() + 20
        while not kids and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
            kids = _children(proc.pid)
        assert kids, "the Spot child never started"
        time.sleep(1.0)  # into grounding, the formula sent
        assert proc.poll() is None, "finished before the signal: grounding too fast"
        os.kill(proc.pid, getattr(signal, name))
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == code, err
    assert "Traceback" not in err
    deadline = time.monotonic() + 5
    while any(_alive(k) for k in kids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(k) for k in kids), f"Spot child {kids} outlived hrli ({name})"
