"""The README's commands, read from the README itself, so the test fails when the README drifts.

The first code block of "Using it" is run command by command, in order, as
written, from a directory laid out like a fresh clone (``domains/`` and
nothing else).  The second block (minutes long, a server, or an extra)
is checked to parse and to name files that exist; ``make test-readme``
(``HRLI_README_ALL=1``) runs it too.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import DOMAINS, ROOT

from hrli.cli import build_parser

README = ROOT / "README.md"


def _blocks() -> list[list[str]]:
    """The ``sh`` code blocks of the "Using it" section, as command lines."""
    text = README.read_text(encoding="utf-8")
    section = text.split("## Using it", 1)[1].split("\n## ", 1)[0]
    blocks = []
    for body in re.findall(r"```sh\n(.*?)```", section, flags=re.S):
        commands: list[str] = []
        pending = ""
        for raw in body.splitlines():
            line = raw.split(" #", 1)[0].rstrip() if not raw.lstrip().startswith("#") else ""
            if not line.strip():
                continue
            if pending:
                line = pending + " " + line.strip()
                pending = ""
            if line.endswith("\\"):
                pending = line[:-1].rstrip()
                continue
            commands.append(line.strip())
        blocks.append(commands)
    return blocks


BLOCKS = _blocks()
RUN, CHECK = BLOCKS[0], BLOCKS[1]


def test_the_readme_has_both_blocks() -> None:
    assert len(BLOCKS) == 2 and len(RUN) >= 10 and len(CHECK) >= 4
    assert all(c.startswith(("hrli ", "hrli-compile ")) for c in RUN + CHECK)


def _argv(command: str) -> list[str]:
    words = shlex.split(command)
    if words[0] == "hrli-compile":
        return [sys.executable, "-c", "import sys; from hrli.cli import compile_main; "
                "sys.exit(compile_main(sys.argv[1:]))", *words[1:]]
    return [sys.executable, "-m", "hrli", *words[1:]]


@pytest.fixture(scope="module")
def clone(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A directory laid out like a fresh clone for what the commands read: ``domains/``."""
    where = tmp_path_factory.mktemp("clone")
    (where / "domains").symlink_to(DOMAINS, target_is_directory=True)
    return where


def test_every_command_of_the_first_block_runs_as_written(clone: Path) -> None:
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    for command in RUN:
        run = subprocess.run(_argv(command), cwd=clone, capture_output=True, text=True,
                             env=env, check=False)
        assert run.returncode == 0, f"{command}\n{run.stderr[-2000:]}"
    # What the commands say they write is there.
    for name in ("gridworld.templates.json", "grid.json", "example.templates.json",
                 "logs/grid.jsonl", "results/gridworld/runs.csv",
                 "results/gridworld/fig_gridworld_gridworld.png", "my-domains/gridworld"):
        assert (clone / name).exists(), name


@pytest.mark.parametrize("command", CHECK)
def test_every_command_of_the_second_block_parses_and_names_real_files(command: str) -> None:
    words = shlex.split(command)
    args = build_parser().parse_args(words[1:])  # SystemExit (exit 2) on a bad option
    assert callable(args.run)
    for word in words[1:]:
        if "/" in word and not word.startswith("-") and Path(word).suffix in (".layout",
                                                                                ".pddl", ".ltl"):
            assert (ROOT / word).is_file(), word


if os.environ.get("HRLI_README_ALL"):  # make test-readme: minutes long, a server, extras

    @pytest.mark.parametrize("command", CHECK)
    def test_the_long_commands_run(command: str, clone: Path) -> None:
        # hrli play serves until stopped: it counts as running once it is still up after
        # 20 s (a bad option or file ends it at once, with exit 2).
        words = shlex.split(command)
        serving = words[1] == "play"
        try:
            run = subprocess.run(_argv(command + (" --no-browser" if serving else "")),
                                 cwd=clone, capture_output=True, text=True,
                                 timeout=20 if serving else 3600, check=False)
        except subprocess.TimeoutExpired:
            assert serving, command
            return
        assert run.returncode == 0, f"{command}\n{run.stderr[-2000:]}"
