"""The PettingZoo loop of docs/runtime.md runs as printed (the ROS client's test is in
test_ros_node.py, beside the node it talks to)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

pytest.importorskip("pettingzoo", reason="PettingZoo (extra 'pettingzoo') is not installed")


def _snippet(name: str) -> str:
    text = (ROOT / "docs" / "runtime.md").read_text()
    block = text.split(f"<!-- snippet: {name} -->", 1)[1]
    return block.split("```python\n", 1)[1].split("```", 1)[0]


def test_the_ten_line_pettingzoo_loop(tmp_path: Path, compiled_gridworld: tuple[str, str]) -> None:
    code = _snippet("pettingzoo-loop")
    assert len(code.strip().splitlines()) <= 10
    shutil.copy(compiled_gridworld[0], tmp_path / "gridworld.templates.json")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    # 500 moves (the default max_moves), then the final frame
    assert out.stdout.startswith("step 500: the human to move"), out.stdout
    assert "violation frequency" in out.stdout
