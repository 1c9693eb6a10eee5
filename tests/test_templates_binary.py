"""The binary templates encoding says what the JSON document says.

Each game is written both ways; the runtime's loader and the verifier's
loader must see the same fields from both files (the JSON side is the
independent reference: its reader predates the binary encoding), and a
damaged binary file is refused with a message, never a traceback.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrli.errors import TemplateFileError
from hrli.fileio import read_array_file
from hrli.runtime.templates import Templates, load_templates
from hrli.solver.verify_load import load_templates as verifier_load

ROOT = Path(__file__).resolve().parents[1]
GRID = [str(ROOT / "domains" / "gridworld" / f) for f in ("domain.pddl", "problem.pddl",
                                                         "task.ltl")]

# A small bare game with names, parallel structure and several priorities.
PG = """parity 5;
0 3 0 1,2 "start";
1 2 1 0,3;
2 1 1 4,5;
3 4 0 3,1;
4 0 0 5,2,4 "loop";
5 5 1 4,0;
"""


def _hrli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "hrli", *args], capture_output=True, text=True,
                          check=False)


@pytest.fixture(scope="module")
def grid_files(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, str]:
    tmp = tmp_path_factory.mktemp("grid")
    js, bn = str(tmp / "t.json"), str(tmp / "t.bin")
    from hrli.driver import compile_files

    result = compile_files(*GRID, progress=False)
    result.save(js, binary=False, timings=False)
    result.save(bn, binary=True, timings=False)
    return js, bn


@pytest.fixture(scope="module")
def game_files(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, str]:
    tmp = tmp_path_factory.mktemp("game")
    pg = tmp / "g.pg"
    pg.write_text(PG)
    js, bn = str(tmp / "g.json"), str(tmp / "g.bin")
    for out in (js, bn):
        proc = _hrli("solve", str(pg), "-o", out, "--no-timings")
        assert proc.returncode in (0, 1), proc.stderr
    return js, bn


def _same_runtime(a: Templates, b: Templates) -> None:
    n, m = a.n_vertices, a.n_edges
    assert (n, m) == (b.n_vertices, b.n_edges)
    # Per-entry queries on an evenly spread sample (every entry of a small game).
    vertices = range(0, n, max(1, n // 1500))
    edges = range(0, m, max(1, m // 1500))
    for key in ("vertex_id", "owner", "priority", "vertex_state", "vertex_automaton_state",
                "source", "target", "cooperative", "zero_sum"):
        assert np.array_equal(np.asarray(getattr(a, key)), np.asarray(getattr(b, key))), key
    assert a.initial == b.initial
    assert list(a.action) == list(b.action)
    assert list(a.vertex_name) == list(b.vertex_name)
    assert [c.tolist() for c in a.condition_sets] == [c.tolist() for c in b.condition_sets]
    for v in vertices:
        assert a.out_edges(v).tolist() == b.out_edges(v).tolist()
    for player in ("robot", "human"):
        ta, tb = a.template(player), b.template(player)
        assert np.array_equal(ta.unsafe, tb.unsafe) and np.array_equal(ta.co_live, tb.co_live)
        assert len(ta.live_groups) == len(tb.live_groups)
        for ga, gb in zip(ta.live_groups, tb.live_groups, strict=True):
            assert (ga.index, ga.condition) == (gb.index, gb.condition)
            assert list(ga.edges) == list(gb.edges)
            assert list(ga.sources) == list(gb.sources)
            assert {v: tuple(es) for v, es in ga.at_source.items()} == dict(gb.at_source.items())
            for e in edges:
                assert (e in ga.edge_set) == (e in gb.edge_set)
        for v in vertices:
            assert ta.groups_at.get(v, ()) == tb.groups_at.get(v, ())
        for e in edges:
            assert ta.groups_of_edge.get(e, ()) == tb.groups_of_edge.get(e, ())
    assert (a.state_atoms is None) == (b.state_atoms is None)
    if a.state_atoms is not None and b.state_atoms is not None:
        assert len(a.state_atoms) == len(b.state_atoms)
        assert all(a.state_atoms[s] == b.state_atoms[s] for s in vertices if s < len(a.state_atoms))
        assert list(a.state_owner or ()) == [int(o) for o in b.state_owner or ()]
        assert list(a.state_label or ()) == [int(x) for x in b.state_label or ()]
        assert dict(a.transitions) == dict(b.transitions)
        for v in vertices:
            g, q = int(a.vertex_state[v]), int(a.vertex_automaton_state[v])
            assert a.vertex_of(g, q) == b.vertex_of(g, q) == v
        assert b.vertex_of(len(a.state_atoms), 0) is None
    assert dict(a.status) == dict(b.status)


def test_runtime_reads_the_same_gridworld(grid_files: tuple[str, str]) -> None:
    _same_runtime(load_templates(grid_files[0]), load_templates(grid_files[1]))


def test_runtime_reads_the_same_bare_game(game_files: tuple[str, str]) -> None:
    _same_runtime(load_templates(game_files[0]), load_templates(game_files[1]))


@pytest.mark.parametrize("which", ["grid_files", "game_files"])
def test_verifier_reads_the_same(which: str, request: pytest.FixtureRequest) -> None:
    js, bn = request.getfixturevalue(which)
    a, b = verifier_load(js), verifier_load(bn)
    for key in ("ids", "owner", "priority", "source", "target", "cooperative", "zero_sum"):
        assert np.array_equal(getattr(a, key), getattr(b, key)), key
    assert a.initial == b.initial and a.robot == b.robot and a.human == b.human
    assert [c.tolist() for c in a.conditions] == [c.tolist() for c in b.conditions]
    for key in ("action", "state", "automaton_state", "names"):
        va, vb = getattr(a, key), getattr(b, key)
        assert (va is None) == (vb is None), key
        if va is not None:
            assert list(va) == [vb[i] for i in range(len(vb))], key
    assert _hrli("verify", bn).returncode == 0


def test_the_file_is_smaller_and_names_are_stored_once(grid_files: tuple[str, str]) -> None:
    js, bn = grid_files
    assert Path(bn).stat().st_size * 3 < Path(js).stat().st_size
    header, arrays = read_array_file(bn)
    assert len(header["actions"]) == len(set(header["actions"]))
    assert arrays["edges.target"].dtype == np.dtype("<u2")  # 6,799 vertices fit 16 bits
    assert all(a.ctypes.data % 64 == 0 for a in arrays.values() if a.size)


def test_format_option_and_extension(tmp_path: Path) -> None:
    out = tmp_path / "x.templates"
    assert _hrli("compile", *GRID, "-o", str(out), "--format", "binary", "-q").returncode == 0
    assert out.read_bytes()[:8] == b"HRLIARR\n"
    from hrli.cli import _binary_output

    assert _binary_output("auto", "g.templates.bin", 0)
    assert not _binary_output("auto", "g.templates.json", 10**9)
    assert _binary_output("auto", None, 10**9) and not _binary_output("auto", None, 10)
    assert not _binary_output("json", "g.bin", 0)


@pytest.mark.parametrize("damage", ["truncate", "header", "target"])
def test_damaged_file_is_refused(grid_files: tuple[str, str], tmp_path: Path,
                                 damage: str) -> None:
    data = bytearray(Path(grid_files[1]).read_bytes())
    header, arrays = read_array_file(grid_files[1])
    if damage == "truncate":
        data = data[: len(data) // 2]
    elif damage == "header":
        data[20:24] = b"\xff\xff\xff\xff"
    else:
        at = header["arrays"]["edges.target"]["offset"]
        data[at : at + 2] = (60000).to_bytes(2, "little")
    bad = tmp_path / "bad.bin"
    bad.write_bytes(bytes(data))
    with pytest.raises(TemplateFileError):
        load_templates(str(bad))
    with pytest.raises(TemplateFileError):
        verifier_load(str(bad))
    if damage != "truncate":
        return
    proc = _hrli("verify", str(bad))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "bad.bin" in proc.stderr
