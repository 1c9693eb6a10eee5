"""Progress on stderr: shown on a terminal or with --show-progress, never with -q or in a pipe."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from hrli import progress
from hrli.cli import main


@pytest.fixture(autouse=True)
def _restore_mode() -> object:
    progress.configure(None)
    yield
    progress.configure(None)


def test_enabled_follows_the_switch_then_the_terminal(monkeypatch: pytest.MonkeyPatch) -> None:
    class Tty:
        def isatty(self) -> bool:
            return True

        def write(self, text: str) -> int:
            return len(text)

        def flush(self) -> None:
            pass

    monkeypatch.setattr(sys, "stderr", Tty())
    assert progress.enabled()
    progress.configure(False)
    assert not progress.enabled()
    assert progress.enabled(True)  # an explicit request wins over the switch
    progress.configure(True)
    monkeypatch.setattr(sys, "stderr", open("/dev/null", "w"))  # noqa: SIM115
    assert progress.enabled()
    progress.configure(None)
    assert not progress.enabled()


def test_a_stage_is_drawn_only_after_the_delay(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    with progress.stage("solve", show=True):
        pass  # ends within DELAY: nothing is drawn
    assert "solve" not in capsys.readouterr().err
    monkeypatch.setattr(progress, "DELAY", 0.0)
    monkeypatch.setattr(progress, "TICK", 0.01)
    with progress.stage("solve", show=True):
        time.sleep(0.1)
    assert "solve" in capsys.readouterr().err


def test_quiet_bars_count_without_drawing(capsys: pytest.CaptureFixture[str]) -> None:
    bar = progress.bar("runs", 3, show=False)
    bar.update(2)
    bar.close()
    assert bar.n == 2 and capsys.readouterr().err == ""


def _compile(tmp_path: Path, *flags: str) -> str:
    run = subprocess.run(
        [sys.executable, "-c",
         "import sys; from hrli import progress; progress.DELAY = 0.0; "
         "from hrli.cli import main; sys.exit(main(sys.argv[1:]))",
         "compile", "gridworld", "-o", str(tmp_path / "g.json"), *flags],
        capture_output=True, text=True, check=False,
    )
    assert run.returncode == 0, run.stderr
    return run.stderr


def test_compile_shows_exploration_only_when_asked(tmp_path: Path) -> None:
    assert "exploring" not in _compile(tmp_path)  # stderr is a pipe here
    shown = _compile(tmp_path, "--show-progress")
    assert "exploring" in shown and "states" in shown
    assert _compile(tmp_path, "--show-progress", "-q") == ""


def test_every_subcommand_takes_the_progress_switches(
    capsys: pytest.CaptureFixture[str],
) -> None:
    for command in ("compile", "solve", "verify", "dump", "simulate", "experiment",
                    "play", "replay", "examples"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        text = capsys.readouterr().out
        assert "--show-progress" in text and "-q" in text, command
