"""Games written with ``--pg`` / ``--hoa`` are read by the peer tools, and agree with us.

CoSMo reads the pgsolver file and must find the same cooperative region;
Spot reads the HOA file and its zero-sum solver must find the same robot
region.  Also: every corner-case game gets an answer or a clear error from
``hrli solve``, and the library entry point works as documented.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import CORNER, GRID

import hrli

COSMO = shutil.which("cosmo") or str(Path(sys.executable).parent / "cosmo")


def _grid_files() -> tuple[str, str, str]:
    return str(GRID / "domain.pddl"), str(GRID / "problem.pddl"), str(GRID / "task.ltl")


@pytest.fixture(scope="module")
def compiled(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path, Path]:
    files = _grid_files()
    tmp = tmp_path_factory.mktemp("peers")
    out, pg, hoa = tmp / "t.json", tmp / "g.pg", tmp / "g.hoa"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "hrli",
            "compile",
            *files,
            "-o",
            str(out),
            "--pg",
            str(pg),
            "--hoa",
            str(hoa),
            "-q",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(out.read_text()), pg, hoa


def test_cosmo_reads_our_pgsolver_file(compiled: tuple[dict, Path, Path]) -> None:
    if not Path(COSMO).exists():
        pytest.skip("cosmo (cosmo-synthesis) is not installed")
    doc, pg, _ = compiled
    with pg.open() as handle:
        proc = subprocess.run(
            [COSMO], stdin=handle, capture_output=True, text=True, timeout=300, check=False
        )
    assert proc.returncode == 0, proc.stderr[-500:]
    line = next(x for x in proc.stdout.splitlines() if x.startswith("Winning Region:"))
    region = sorted(int(v) for v in re.findall(r"\d+", line.split(":", 1)[1]))
    assert region == doc["winning_regions"]["cooperative"]


def test_spot_reads_our_hoa_file(compiled: tuple[dict, Path, Path]) -> None:
    spot = pytest.importorskip("spot")
    doc, _, hoa = compiled
    aut = spot.automaton(str(hoa))
    players = spot.get_state_players(aut)
    # spot-state-player 1 = the robot = owner 0 in our file.
    assert [0 if p else 1 for p in players] == doc["vertices"]["owner"]
    assert spot.solve_parity_game(aut) is not None
    won = spot.get_state_winners(aut)
    robot = sorted(v for v in range(aut.num_states()) if won[v])
    # The paper (Example 3): the robot cannot win the gridworld alone.
    assert robot == doc["winning_regions"]["zero_sum"] == []


def test_library_entry_point() -> None:
    files = _grid_files()
    result = hrli.compile(*files)
    assert result.game.n == 6799
    assert bool(np.all(result.templates.cooperative))
    doc = json.loads(result.to_json(timings=False))
    assert doc["format"] == "hrli-templates" and doc["version"] == 1
    assert doc["status"] == {"cooperative_win": True, "wins_alone": False}


@pytest.mark.parametrize("name", sorted(p.name for p in CORNER.glob("*")))
def test_every_corner_game_gets_an_answer_or_a_clear_error(name: str, tmp_path: Path) -> None:
    out = tmp_path / "t.json"
    proc = subprocess.run(
        [sys.executable, "-m", "hrli", "solve", str(CORNER / name), "-o", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert "Traceback" not in proc.stderr
    if proc.returncode == 2:
        # A clear error names the file, and no output is left behind.
        assert name in proc.stderr and not out.exists()
    else:
        assert proc.returncode in (0, 1), proc.stderr
        doc = json.loads(out.read_text())
        win = doc["initial_vertex"] in doc["winning_regions"]["cooperative"]
        assert (proc.returncode == 0) == win
