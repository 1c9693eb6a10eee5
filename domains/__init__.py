"""The bundled domains (package ``hrli.domains``), and the names that reach them.

Every subdirectory of this package that holds a ``domain.pddl`` is a bundled
domain, named after the directory.  Its other files are found by name:

* ``problem.pddl`` is the default problem, ``problem-X.pddl`` the problem ``X``;
* ``task.ltl`` is the default task, ``task-X.ltl`` the task ``X``.

A command that takes PDDL and task files also takes a *domain name*::

    DOMAIN[:TASK][@PROBLEM]       gridworld, overcooked:compatible,
                                  overcooked:identical@small

which stands for the domain file, the problem and the task.  Without
``:TASK`` the default task is used (``task.ltl``, or the only task there is;
with several and no default the error lists them); likewise for
``@PROBLEM``.  When another file is given beside the name (``hrli compile
overcooked my-task.ltl``), the name stands for the domain and problem only.
A directory laid out the same way (one written by ``hrli examples DIR``)
is accepted in place of a name, so an edited copy is used just like the
original.  See docs/domains.md.

The files are package data, reached with :mod:`importlib.resources`, so
they are there wherever hrli is installed.  This module is neutral: it
imports nothing from hrli but :mod:`hrli.errors` and :mod:`hrli.fileio`.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from hrli.errors import HrliError, did_you_mean
from hrli.fileio import write_text_atomic

#: ``DOMAIN[:TASK][@PROBLEM]``; the parts are file-name stems without dots, so
#: ``domain.pddl`` always reads as a path.
_NAME = re.compile(
    r"(?P<domain>[A-Za-z0-9_][A-Za-z0-9_-]*)"
    r"(?::(?P<task>[A-Za-z0-9_][A-Za-z0-9_-]*))?"
    r"(?:@(?P<problem>[A-Za-z0-9_][A-Za-z0-9_-]*))?"
)
#: Files copied by :func:`copy_examples`: the inputs and their notes.
_SUFFIXES = (".pddl", ".ltl", ".layout", ".md", ".txt")


def root() -> Path:
    """The directory of the bundled domains.

    hrli is installed as plain files (a wheel or an editable install), so
    the package's resources are a directory on disk.
    """
    where = resources.files(__name__)
    if not isinstance(where, Path):  # e.g. imported from a zip archive
        raise HrliError(
            f"the bundled domains are not a directory on disk ({where}); "
            "install hrli from a wheel or a source tree"
        )
    return where


@dataclass(frozen=True)
class Domain:
    """A domain directory: ``domain.pddl`` with its problems and tasks.

    ``problems`` and ``tasks`` map a name to a file; the default file
    (``problem.pddl``, ``task.ltl``) has the name ``""``.
    """

    name: str
    directory: Path
    problems: dict[str, Path]
    tasks: dict[str, Path]

    @property
    def domain(self) -> Path:
        """The domain file, ``domain.pddl`` of the directory."""
        return self.directory / "domain.pddl"

    def problem(self, name: str | None = None) -> Path:
        """The problem ``name``, or the default one."""
        return self._pick(self.problems, name, "problem", "@")

    def task(self, name: str | None = None) -> Path:
        """The task ``name``, or the default one."""
        return self._pick(self.tasks, name, "task", ":")

    def _pick(self, files: dict[str, Path], name: str | None, kind: str, mark: str) -> Path:
        if name is None:
            if "" in files:
                return files[""]
            if len(files) == 1:
                return next(iter(files.values()))
            choices = ", ".join(f"{self.name}{mark}{k}" for k in sorted(files) if k)
            raise HrliError(
                f"domain {self.name} has no default {kind}; name one: {choices}"
                if files
                else f"domain {self.name} has no {kind} file ({kind}*.{_ext(kind)})"
            )
        if name not in files:
            hint = did_you_mean(name, [k for k in files if k])
            known = ", ".join(sorted(k or f"(default {kind}.{_ext(kind)})" for k in files))
            raise HrliError(
                f"domain {self.name} has no {kind} {name!r}"
                + (f" ({hint})" if hint else "")
                + f"; it has: {known or 'none'}"
            )
        return files[name]


def _ext(kind: str) -> str:
    return "pddl" if kind == "problem" else "ltl"


def _variants(directory: Path, stem: str, suffix: str) -> dict[str, Path]:
    out: dict[str, Path] = {}
    for path in sorted(directory.iterdir()):
        if not path.is_file() or path.suffix != suffix:
            continue
        if path.stem == stem:
            out[""] = path
        elif path.stem.startswith(stem + "-"):
            out[path.stem[len(stem) + 1 :]] = path
    return out


def read_domain(directory: str | os.PathLike[str], name: str | None = None) -> Domain:
    """The domain laid out in ``directory`` (``domain.pddl``, ``problem*.pddl``, ``task*.ltl``)."""
    path = Path(directory)
    if not (path / "domain.pddl").is_file():
        raise HrliError(f"{directory}: a domain directory needs a domain.pddl")
    return Domain(
        name or path.name,
        path,
        _variants(path, "problem", ".pddl"),
        _variants(path, "task", ".ltl"),
    )


def bundled() -> dict[str, Domain]:
    """Every bundled domain, by name, in name order."""
    base = root()
    return {
        d.name: read_domain(d)
        for d in sorted(base.iterdir(), key=lambda p: p.name)
        if d.is_dir() and (d / "domain.pddl").is_file()
    }


def lookup(name: str) -> Domain:
    """The bundled domain ``name``; the error names the bundled ones."""
    domains = bundled()
    if name in domains:
        return domains[name]
    hint = did_you_mean(name, domains)
    raise HrliError(
        f"{name}: neither a file nor a bundled domain"
        + (f" ({hint})" if hint else "")
        + f"; bundled: {', '.join(domains) or 'none'} (hrli examples DIR copies them out)"
    )


def resolve(spec: str, *, with_task: bool = True) -> list[str]:
    """The files a domain name ``DOMAIN[:TASK][@PROBLEM]`` stands for.

    ``[domain, problem, task]``, or ``[domain, problem]`` when ``with_task``
    is false (another argument supplies the task; then naming ``:TASK``
    is an error).
    """
    match = _NAME.fullmatch(spec)
    if match is None:
        raise HrliError(f"{spec}: not a file, and not a domain name (DOMAIN[:TASK][@PROBLEM])")
    domain = lookup(match["domain"])
    files = [domain.domain, domain.problem(match["problem"])]
    if with_task:
        files.append(domain.task(match["task"]))
    elif match["task"] is not None:
        raise HrliError(f"{spec}: names a task, and a task file is given as well")
    return [str(f) for f in files]


def is_name(arg: str) -> bool:
    """Whether ``arg`` reads as a domain name rather than a path to a file."""
    return arg != "-" and not os.path.exists(arg) and _NAME.fullmatch(arg) is not None


def expand_inputs(args: Sequence[str]) -> list[str]:
    """Command-line inputs with domain names and domain directories replaced by their files.

    Existing files and ``-`` (standard input) stay as they are.  A name or
    directory given alone stands for domain, problem and task; given with
    other files, for domain and problem (the others bring the task).
    """
    out: list[str] = []
    alone = len(args) == 1
    for arg in args:
        if os.path.isdir(arg):
            domain = read_domain(arg)
            out += [str(domain.domain), str(domain.problem())]
            if alone:
                out.append(str(domain.task()))
        elif is_name(arg):
            out += resolve(arg, with_task=alone or ":" in arg)
        else:
            out.append(arg)
    return out


def copy_examples(target: str | os.PathLike[str], *, force: bool = False) -> list[Path]:
    """Copy every bundled domain into ``target/<name>/``; returns the files written.

    An existing file with other content is left alone (an error names it)
    unless ``force``; nothing is written then.
    """
    dest = Path(target)
    plan: list[tuple[Path, str]] = []
    for name, domain in bundled().items():
        for src in sorted(domain.directory.iterdir()):
            if src.is_file() and src.suffix in _SUFFIXES:
                plan.append((dest / name / src.name, src.read_text(encoding="utf-8")))
    if not force:
        for path, text in plan:
            if path.exists() and path.read_text(encoding="utf-8", errors="replace") != text:
                raise HrliError(f"{path} exists and differs from the bundled file (use --force)")
    for path, text in plan:
        write_text_atomic(path, text)
    return [path for path, _ in plan]
