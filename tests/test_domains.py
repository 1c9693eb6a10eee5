"""The bundled domains: names, package data, ``hrli examples``, and the packaging of data."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import hrli.domains as domains
from hrli.cli import main
from hrli.errors import HrliError

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "domains"


def test_root_is_the_source_folder_in_a_development_install() -> None:
    assert domains.root().resolve() == SOURCE.resolve()


def test_every_domain_directory_is_bundled() -> None:
    expected = sorted(d.name for d in SOURCE.iterdir() if (d / "domain.pddl").is_file())
    assert list(domains.bundled()) == expected
    assert {"gridworld", "overcooked"} <= set(expected)


def test_names_map_to_domain_problem_and_task() -> None:
    grid = SOURCE / "gridworld"
    assert domains.resolve("gridworld") == [
        str(grid / "domain.pddl"),
        str(grid / "problem.pddl"),
        str(grid / "task.ltl"),
    ]
    oc = SOURCE / "overcooked"
    assert domains.resolve("overcooked:compatible@small") == [
        str(oc / "domain.pddl"),
        str(oc / "problem-small.pddl"),
        str(oc / "task-compatible.ltl"),
    ]
    assert domains.resolve("overcooked", with_task=False) == [
        str(oc / "domain.pddl"),
        str(oc / "problem.pddl"),
    ]


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ("overcooked", ["no default task", "overcooked:compatible", "overcooked:identical"]),
        ("overcooked:compatibel", ["no task 'compatibel'", "did you mean 'compatible'"]),
        ("overcooked:identical@tiny", ["no problem 'tiny'", "small"]),
        ("gridwrld", ["neither a file nor a bundled domain", "did you mean 'gridworld'"]),
    ],
)
def test_bad_names_say_what_there_is(spec: str, words: list[str]) -> None:
    with pytest.raises(HrliError) as info:
        domains.resolve(spec)
    for word in words:
        assert word in str(info.value)


def test_paths_are_never_names(tmp_path: Path) -> None:
    assert not domains.is_name("domain.pddl")  # a missing file stays a path
    assert not domains.is_name("-")
    (tmp_path / "gridworld").write_text("(define)")
    assert not domains.is_name(str(tmp_path / "gridworld"))


def test_expand_inputs_name_alone_or_with_a_task() -> None:
    task = str(SOURCE / "overcooked" / "task-identical.ltl")
    assert domains.expand_inputs(["overcooked", task]) == [
        *domains.resolve("overcooked", with_task=False),
        task,
    ]
    assert domains.expand_inputs(["gridworld"]) == domains.resolve("gridworld")


def test_examples_copy_is_used_like_the_original(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["examples", str(tmp_path / "ex"), "-q"]) == 0
    for name in domains.bundled():
        for src in (SOURCE / name).iterdir():
            if src.suffix in (".pddl", ".ltl"):
                assert (tmp_path / "ex" / name / src.name).read_bytes() == src.read_bytes()
    # Copying again is a no-op; an edited file is protected unless --force.
    assert main(["examples", str(tmp_path / "ex"), "-q"]) == 0
    edited = tmp_path / "ex" / "gridworld" / "task.ltl"
    edited.write_text(edited.read_text() + "\n# edited\n")
    assert main(["examples", str(tmp_path / "ex"), "-q"]) == 2
    assert "exists and differs" in capsys.readouterr().err
    assert edited.read_text().endswith("# edited\n")
    out = tmp_path / "grid.json"
    assert main(["compile", str(tmp_path / "ex" / "gridworld"), "-o", str(out), "-q"]) == 0
    assert json.loads(out.read_text())["stats"]["states"] == 6799


def test_compile_a_name_writes_templates_named_after_it(tmp_path: Path) -> None:
    run = subprocess.run(
        [sys.executable, "-m", "hrli", "compile", "gridworld", "-q"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 0, run.stderr
    doc = json.loads((tmp_path / "gridworld.templates.json").read_text())
    assert doc["stats"]["states"] == 6799  # the paper's gridworld (docs/experiments.md)


def test_every_data_directory_is_a_listed_package() -> None:
    """setuptools warns about (and may drop) data directories missing from ``packages``."""
    tomllib = pytest.importorskip("tomllib", reason="tomllib is new in Python 3.11")
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    packages = set(config["packages"])
    for name in domains.bundled():
        assert f"hrli.domains.{name}" in packages
    assert {"hrli.schema", "hrli.runtime.play.static"} <= packages
