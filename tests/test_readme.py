"""The README's library example runs as written, and does what its comments say."""

from __future__ import annotations

import contextlib
import io
import os
import re

from conftest import ROOT


def _library_example() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    after = text[text.index("As a library") :]
    match = re.search(r"```python\n(.*?)```", after, re.S)
    assert match is not None, "README.md: no python block after 'As a library'"
    return match.group(1)


def test_the_controller_loop_of_the_readme_runs() -> None:
    code = _library_example()
    assert len(code.strip().splitlines()) <= 12, "the example is meant to stay short"
    namespace: dict[str, object] = {}
    out = io.StringIO()
    cwd = os.getcwd()
    os.chdir(ROOT)  # the example names the bundled domain by a relative path
    try:
        with contextlib.redirect_stdout(out):
            exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102 - our own README
    finally:
        os.chdir(cwd)
    ctrl = namespace["ctrl"]
    history = list(ctrl.history)  # type: ignore[attr-defined]
    assert len(history) == 200
    # the human moves first in the gridworld (task.ltl: `first human`), then they alternate
    assert [m.player for m in history] == ["human", "robot"] * 100
    lines = out.getvalue().splitlines()
    robot_lines = [ln for ln in lines if ln.startswith("robot: ")]
    assert [ln.removeprefix("robot: ") for ln in robot_lines] == [
        m.action for m in history if m.player == "robot"
    ]
    # the human of the example ignores the feedback, so the robot speaks up at some point
    said = [ln for ln in lines if ln.startswith("robot says: ") and ln != "robot says: []"]
    assert said, "the robot never gave feedback"
