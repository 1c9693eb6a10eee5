"""Deeply nested input and odd encodings: a result or a positioned error, never
a RecursionError traceback, never the wrong file blamed.

Reproducers: 1,000 nested ``(and`` in a precondition; 500 nested ``!``, a flat
``adj & adj & …`` of 500 terms, a chain of 1,000 definitions and a doubling
chain ``e_i := e_{i-1} & e_{i-1}`` in a task file; 100,000 nested JSON
brackets; a domain with a UTF-8 byte-order mark, in UTF-16, empty, binary,
with a Latin-1 byte.
"""

from __future__ import annotations

import codecs
import json
from pathlib import Path

import pytest

from hrli.cli import main
from hrli.compiler.pddl import load_pddl
from hrli.driver import split_inputs
from hrli.errors import HrliError, PDDLSyntaxError, SourceError

ROOT = Path(__file__).resolve().parents[1]
GRID = ROOT / "domains" / "gridworld"
DOMAIN = (GRID / "domain.pddl").read_text()
PROBLEM = str(GRID / "problem.pddl")
TASK = (GRID / "task.ltl").read_text()
GOAL = "robot: G F (adj & major)"


def _task(tmp_path: Path, text: str) -> str:
    path = tmp_path / "task.ltl"
    path.write_text(text)
    return str(path)


def _compile(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(["compile", *argv])
    err = capsys.readouterr().err
    assert "Traceback" not in err and "RecursionError" not in err, err
    return code, err


def test_a_thousand_nested_ands_in_pddl_compile(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    deep = "(and " * 1000 + "(blue ?c)" + ")" * 1000
    domain = tmp_path / "domain.pddl"
    domain.write_text(DOMAIN.replace(":precondition (blue ?c)", ":precondition " + deep, 1))
    out = tmp_path / "o.json"
    code, err = _compile([str(domain), PROBLEM, str(GRID / "task.ltl"), "-o", str(out)], capsys)
    assert code == 0, err
    # The nesting is only a conjunction of one atom: the game is the usual one.
    assert json.loads(out.read_text())["stats"]["states"] == 6799


@pytest.mark.parametrize(
    ("name", "goal"),
    [
        ("500 nested !", "robot: " + "!" * 500 + "adj"),
        ("500 nested X(", "robot: G F " + "X(" * 500 + "adj" + ")" * 500),
        ("flat conjunction of 500", "robot: G F (" + " & ".join(["adj"] * 500) + ")"),
        (
            "chain of 1,000 definitions",
            "define d0 := adj\n"
            + "".join(f"define d{i} := d{i - 1} & adj\n" for i in range(1, 1001))
            + "robot: G F d1000",
        ),
        (
            "doubling chain of 60 definitions (2^60 leaves if expanded as a tree)",
            "define e0 := adj\n"
            + "".join(f"define e{i} := e{i - 1} & e{i - 1}\n" for i in range(1, 61))
            + "robot: G F e60",
        ),
    ],
)
def test_deep_task_formulas_compile(
    name: str, goal: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    task = _task(tmp_path, TASK.replace(GOAL, goal))
    out = tmp_path / "o.json"
    code, err = _compile([str(GRID / "domain.pddl"), PROBLEM, task, "-o", str(out)], capsys)
    assert code == 0, (name, err)
    assert json.loads(out.read_text())["stats"]["states"] == 6799


def test_pddl_nested_beyond_the_limit_is_a_positioned_error(tmp_path: Path) -> None:
    # Read on the test's own thread (recursion limit 1,000): 3,000 levels are too deep.
    deep = "(and " * 3000 + "(blue ?c)" + ")" * 3000
    domain = tmp_path / "domain.pddl"
    domain.write_text(DOMAIN.replace(":precondition (blue ?c)", ":precondition " + deep, 1))
    with pytest.raises(PDDLSyntaxError) as info:
        load_pddl(str(domain), PROBLEM)
    err = info.value
    assert err.pos is not None and err.pos.file == str(domain)
    assert err.pos.line == DOMAIN.splitlines().index(
        next(x for x in DOMAIN.splitlines() if ":precondition (blue ?c)" in x)
    ) + 1
    assert "nested too deeply" in err.message and "3,00" in err.message


def test_deeply_nested_json_is_a_positioned_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "t.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    assert main(["verify", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}:1:201: JSON nested more than 200 levels deep" in err
    assert "Traceback" not in err


# -- encodings and which file is which ------------------------------------------------


def test_a_domain_with_a_utf8_bom_is_still_pddl(tmp_path: Path) -> None:
    domain = tmp_path / "domain.pddl"
    domain.write_bytes(codecs.BOM_UTF8 + DOMAIN.encode())
    pddl, task = split_inputs((str(domain), PROBLEM, str(GRID / "task.ltl")))
    assert pddl == [str(domain), PROBLEM] and task == str(GRID / "task.ltl")
    assert load_pddl(str(domain), PROBLEM)[0].name == "gridworld"


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (codecs.BOM_UTF16_LE + DOMAIN.encode("utf-16-le"), "is UTF-16 text; hrli reads UTF-8"),
        (b"", "the file is empty"),
        (b"  \n\n", "the file is empty"),
        (b"\x7fELF\x02\x01\x01\x00\x00", "binary file"),
    ],
)
def test_a_domain_that_is_not_utf8_text_is_named(
    content: bytes, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    domain = tmp_path / "domain.pddl"
    domain.write_bytes(content)
    code, err = _compile([str(domain), PROBLEM, str(GRID / "task.ltl"), "--check"], capsys)
    assert code == 2
    assert "two task files" not in err
    assert f"{domain}:1:" in err and message in err


def test_a_latin1_byte_is_reported_as_line_and_column_of_the_right_file(
    tmp_path: Path,
) -> None:
    lines = DOMAIN.splitlines(keepends=True)
    lines[2] = lines[2].replace("; ", "; caf\xe9 ", 1)
    domain = tmp_path / "domain.pddl"
    domain.write_bytes("".join(lines).encode("latin-1"))
    with pytest.raises(SourceError) as info:
        split_inputs((str(domain), PROBLEM, str(GRID / "task.ltl")))
    err = info.value
    assert err.pos is not None and err.pos.file == str(domain)
    assert (err.pos.line, err.pos.column) == (3, lines[2].index("\xe9") + 1)
    assert "byte 0xe9" in err.message


def test_a_task_with_a_latin1_byte_blames_the_task(tmp_path: Path) -> None:
    from hrli.compiler.task import load_task

    task = tmp_path / "task.ltl"
    task.write_bytes(TASK.replace("first human", "first human # \xe9").encode("latin-1"))
    domain, problem = load_pddl(str(GRID / "domain.pddl"), PROBLEM)
    with pytest.raises(HrliError) as info:
        load_task(str(task), domain, problem)
    assert str(info.value).startswith(f"{task}:3:15: error: not UTF-8 text: byte 0xe9")


def test_a_damaged_domain_is_still_taken_for_pddl(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # The first "(" deleted: the file no longer starts with "(", but it is a
    # domain, and its syntax error must be reported against it.
    domain = tmp_path / "domain.pddl"
    domain.write_text(DOMAIN.replace("(define (domain", "define (domain", 1))
    code, err = _compile([str(domain), PROBLEM, str(GRID / "task.ltl"), "--check"], capsys)
    assert code == 2 and f"{domain}:" in err and "two task files" not in err
