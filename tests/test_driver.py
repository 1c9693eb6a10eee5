"""The driver: one composer for every command, strings and unified-planning as inputs.

Byte-identity is checked against the file path, which is what ``hrli
compile`` writes (tests/test_cli.py checks that against the JSON schema and
across runs); the UP path goes through unified-planning's own writer, an
independent spelling of the same PDDL.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

import hrli
import hrli.compiler.ground
from hrli.cli import main
from hrli.driver import Compilation, CompileOptions, compile_pair, read_inputs

ROOT = Path(__file__).resolve().parent.parent
GRID = ROOT / "domains" / "gridworld"
OC = ROOT / "domains" / "overcooked"
MODELS = {
    "gridworld": (GRID / "domain.pddl", GRID / "problem.pddl", GRID / "task.ltl"),
    "overcooked": (OC / "domain.pddl", OC / "problem.pddl", OC / "task-compatible.ltl"),
}


def _texts(files: tuple[Path, ...]) -> list[str]:
    return [f.read_text(encoding="utf-8") for f in files]


@pytest.fixture(scope="module", params=sorted(MODELS))
def model(request: pytest.FixtureRequest) -> tuple[tuple[str, ...], str]:
    files = tuple(str(f) for f in MODELS[request.param])
    return files, hrli.compile(*files).to_json(timings=False)


def test_compile_text_is_the_file_path(model: tuple[tuple[str, ...], str]) -> None:
    files, expected = model
    texts = _texts(tuple(Path(f) for f in files))
    assert hrli.compile_text(*texts, names=files).to_json(timings=False) == expected
    # with the default names only the document's `source` differs
    doc = json.loads(hrli.compile_text(*texts).to_json(timings=False))
    assert doc.pop("source") == {"kind": "pddl", "files": ["<domain>", "<problem>", "<task>"],
                                 "task": "<task>"}
    want = json.loads(expected)
    want.pop("source")
    assert doc == want


def test_unified_planning_problem_is_the_file_path(model: tuple[tuple[str, ...], str]) -> None:
    reader = pytest.importorskip("unified_planning.io").PDDLReader
    files, expected = model
    problem = reader().parse_problem(files[0], files[1])
    warnings: list[object] = []
    result = hrli.compile_up(problem, Path(files[2]).read_text(encoding="utf-8"), names=files,
                             on_warning=warnings.append)
    assert result.to_json(timings=False) == expected
    # UP declares only :strips :typing; what its PDDL uses is inferred, with a warning
    assert warnings and all("needs the requirement" in str(w) for w in warnings)
    with pytest.raises(hrli.HrliError, match="needs the requirement"):
        hrli.compile_up(problem, Path(files[2]).read_text(encoding="utf-8"), strict=True)


def test_compile_text_errors_name_the_text_line_and_column() -> None:
    domain, problem, task = _texts(MODELS["gridworld"])
    broken = domain.replace("(:action remove-blue", "(:action remove-blue (", 1)
    line = broken[: broken.index("(:action remove-blue (")].count("\n") + 1
    with pytest.raises(hrli.HrliError) as err:
        hrli.compile_text(broken, problem, task)
    assert str(err.value).startswith(f"<domain>:{line}:")
    with pytest.raises(hrli.HrliError) as err:
        hrli.compile_text(domain, problem.replace("c33", "c34", 1), task)
    assert str(err.value).startswith("<problem>:")
    bad_task = task.replace("G F diag", "G F diagg")
    with pytest.raises(hrli.HrliError) as err:
        hrli.compile_text(domain, problem, bad_task)
    row = bad_task.splitlines().index("human: G F diagg") + 1
    column = "human: G F diagg".index("diagg") + 1
    assert str(err.value).startswith(f"<task>:{row}:{column}: ")
    with pytest.raises(hrli.HrliError, match="the options are"):
        hrli.compile_text(domain, problem, task, max_state=3)


def test_pair_from_one_grounding_equals_two_compiles(monkeypatch: pytest.MonkeyPatch) -> None:
    files = tuple(str(f) for f in MODELS["gridworld"])
    calls = []
    real = hrli.compiler.ground.build_state_graph

    def counting(*args: object, **kwargs: object) -> object:
        calls.append(1)
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(hrli.compiler.ground, "build_state_graph", counting)
    robot, human = compile_pair(files)
    assert len(calls) == 1 and human is not None
    assert robot.to_json(timings=False) == hrli.compile(*files).to_json(timings=False)
    assert human.to_json(timings=False) == hrli.compile(*files, objective="human").to_json(
        timings=False)
    assert robot.graph is human.graph


def test_each_input_file_is_read_once(monkeypatch: pytest.MonkeyPatch) -> None:
    files = [str(f) for f in MODELS["gridworld"]]
    opened: list[str] = []
    real_open = os.open

    def counting(path: object, *args: object, **kwargs: object) -> int:
        if os.fspath(path) in files:  # type: ignore[arg-type]
            opened.append(os.fspath(path))  # type: ignore[arg-type]
        return real_open(path, *args, **kwargs)  # type: ignore[arg-type]

    real_builtin = open

    def counting_builtin(path: object, *args: object, **kwargs: object) -> object:
        if isinstance(path, str) and path in files:
            opened.append(path)
        return real_builtin(path, *args, **kwargs)  # type: ignore[call-overload]

    monkeypatch.setattr(os, "open", counting)
    monkeypatch.setattr("builtins.open", counting_builtin)
    hrli.compile(*files)
    assert sorted(opened) == sorted(files)


def test_every_stage_and_writer_is_timed(tmp_path: Path) -> None:
    files = [str(f) for f in MODELS["gridworld"]]
    result = hrli.compile(*files)
    assert set(result.timings) == {"parse", "ground", "automaton", "product", "solve"}
    out, hoa, pg = tmp_path / "t.json", tmp_path / "g.hoa", tmp_path / "g.pg"
    seconds = result.save(out, hoa=hoa, pg=pg)
    assert set(seconds) == {"export", "hoa", "pg"} and set(seconds) <= set(result.timings)
    assert hoa.read_text().startswith("HOA: v1") and pg.read_text().startswith("parity")
    # the file has the compile stages' timings (its own export is still running)
    assert set(json.loads(out.read_text())["timings"]) == {
        "parse", "ground", "automaton", "product", "solve"}
    ctrl = result.controller(seed=1, alpha=0.1)
    assert ctrl.turn == "human" and ctrl.alpha == 0.1
    with pytest.raises(hrli.HrliError, match="robot"):
        hrli.compile(*files, objective="human").controller()


def test_dump_honours_every_compile_option(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    files = [str(f) for f in MODELS["gridworld"]]
    assert main(["dump", *files, "--until", "automaton", "--objective", "human"]) == 0
    out = capsys.readouterr().out
    # the human's formula G F diag; diag is the third proposition (robot's adj, major first)
    assert "Spot input G(F(p2)) (the human's formula)" in out
    assert main(["dump", *files, "--until", "ground", "--max-states", "10"]) == 2
    assert "10" in capsys.readouterr().err
    # a requirement left out: inferred with a warning, an error under --strict
    sloppy = tmp_path / "domain.pddl"
    sloppy.write_text(Path(files[0]).read_text().replace(" :disjunctive-preconditions", "", 1))
    assert main(["dump", str(sloppy), *files[1:], "--until", "parse"]) == 0
    assert "warning" in capsys.readouterr().err
    assert main(["dump", str(sloppy), *files[1:], "--until", "parse", "--strict"]) == 2
    assert ":disjunctive-preconditions" in capsys.readouterr().err


def test_simulate_grounds_overcooked_once(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    calls = []
    real = hrli.compiler.ground.build_state_graph

    def counting(*args: object, **kwargs: object) -> object:
        calls.append(1)
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(hrli.compiler.ground, "build_state_graph", counting)
    files = [str(f) for f in MODELS["overcooked"]]
    assert main(["simulate", *files, "--max-moves", "6", "--seed", "3"]) == 0
    assert len(calls) == 1
    trace = capsys.readouterr().out
    assert trace.count(" human ") + trace.count(" robot ") >= 6


def test_compilation_runs_stages_on_demand() -> None:
    files = [str(f) for f in MODELS["gridworld"]]
    with Compilation(read_inputs(files), CompileOptions(), objectives=()) as run:
        parsed = run.parse()
        assert parsed.domain.name == "gridworld" and run.propositions == ("adj", "major", "diag")
        assert set(run.seconds) == {"parse"}
        assert run.ground() is run.ground() and run.ground().n_states > 0
        assert set(run.seconds) == {"parse", "ground"}
