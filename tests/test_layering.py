"""Who may import whom (docs/architecture.md, "The import rule"), checked on the source.

Every module of the package is parsed with :mod:`ast`; every import counts,
at the top, inside a function (lazy) or under ``TYPE_CHECKING``, and so does
``importlib.import_module("hrli.…")`` with a literal name.  The rule:

* ``hrli.errors``, ``hrli.fileio``, ``hrli.textfile`` and ``hrli.progress``
  are neutral: they import nothing of hrli but each other, in that order
  (errors first: it imports nothing);
* ``hrli.grammars`` imports nothing of hrli (it is data for the compiler);
  ``hrli.domains`` (the bundled domains, and the writer of Overcooked-AI layouts as
  PDDL) only the neutral modules;
* ``hrli.solver`` stands alone: the neutral modules and itself;
* ``hrli.compiler`` reads the grammars and builds the solver's game types:
  the neutral modules, the grammars, itself and ``hrli.solver.game`` (for the
  symbolic backend ``hrli.solver.bdd`` and ``hrli.solver.symbolic``, where the
  symbolic game type lives beside its solver);
* ``hrli.runtime`` reads only the templates contract: the neutral modules and
  itself (never the compiler, the solver, the driver or the CLI);
* ``hrli.envs`` (the bridges) drive the runtime: the neutral modules, the
  runtime and themselves;
* the driver (``hrli.driver``, ``hrli.dump``, ``hrli.symbolic_result``)
  composes the stages and may import all of them but the CLI; the CLI
  (``hrli.cli``, ``hrli.overcooked_cli``) and the package's ``__init__`` sit
  on top.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: package directory -> dotted name (pyproject.toml's package-dir)
PACKAGES = {
    "hrli": "hrli",
    "grammars": "hrli.grammars",
    "compiler": "hrli.compiler",
    "solver": "hrli.solver",
    "runtime": "hrli.runtime",
    "envs": "hrli.envs",
    "domains": "hrli.domains",
}
NEUTRAL = ("hrli.errors", "hrli.fileio", "hrli.textfile", "hrli.progress")
TOP = ("hrli", "hrli.cli", "hrli.overcooked_cli", "hrli.__main__")
GAME_TYPES = ("hrli.solver.game", "hrli.solver.bdd", "hrli.solver.symbolic")
DRIVER = ("hrli.driver", "hrli.dump", "hrli.symbolic_result")


def allowed(importer: str, imported: str) -> bool:
    """May module ``importer`` import module ``imported`` (both of hrli)?"""

    def within(name: str, *prefixes: str) -> bool:
        return any(name == p or name.startswith(p + ".") for p in prefixes)

    if importer in TOP:
        return True
    if importer in DRIVER:
        return not within(imported, "hrli.cli")
    if importer in NEUTRAL:  # each may use the ones before it
        return imported in NEUTRAL[: NEUTRAL.index(importer)]
    if within(importer, "hrli.grammars"):
        return False
    if within(importer, "hrli.domains"):
        return within(imported, *NEUTRAL, "hrli.domains")
    if within(importer, "hrli.solver"):
        return within(imported, *NEUTRAL, "hrli.solver")
    if within(importer, "hrli.compiler"):
        return within(imported, *NEUTRAL, "hrli.grammars", "hrli.compiler", *GAME_TYPES)
    if within(importer, "hrli.runtime"):
        return within(imported, *NEUTRAL, "hrli.runtime")
    if within(importer, "hrli.envs"):
        return within(imported, *NEUTRAL, "hrli.runtime", "hrli.envs")
    raise AssertionError(f"module {importer} has no place in the import rule")


def modules() -> Iterator[tuple[str, Path]]:
    for directory, package in PACKAGES.items():
        base = ROOT / directory
        if not base.is_dir():
            continue
        for path in sorted(base.rglob("*.py")):
            parts = list(path.relative_to(base).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            yield ".".join([package, *parts]), path


def imports(
    name: str, path: Path, known: frozenset[str] = frozenset()
) -> Iterator[tuple[str, int]]:
    """The hrli modules ``name`` imports, with line numbers (relative imports resolved).

    ``from package import module`` imports that module (``known`` are the
    module names); ``from module import name`` imports the module.
    """
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    is_package = path.name == "__init__.py"
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")
                base = base if is_package else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            for alias in node.names:  # ``from hrli.compiler import task`` imports a module
                sub = f"{module}.{alias.name}"
                yield (sub if sub in known else module), node.lineno
        elif (
            isinstance(node, ast.Call)
            and getattr(node.func, "attr", getattr(node.func, "id", None))
            in ("import_module", "__import__")
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            yield node.args[0].value, node.lineno


def _is_module(dotted: str, known: set[str]) -> str | None:
    """The hrli module ``dotted`` names (``from m import name`` may name a function)."""
    while dotted:
        if dotted in known:
            return dotted
        dotted = dotted.rpartition(".")[0]
    return None


def test_every_import_follows_the_rule() -> None:
    found = dict(modules())
    known = set(found)
    assert {"hrli.driver", "hrli.runtime.controller", "hrli.compiler.task"} <= known
    broken = []
    for name, path in found.items():
        for target, line in imports(name, path, frozenset(known)):
            if not (target == "hrli" or target.startswith("hrli.")):
                continue
            module = _is_module(target, known)
            if module is None or module == name:
                continue
            if not allowed(name, module):
                broken.append(f"{path.relative_to(ROOT)}:{line}: {name} imports {module}")
    assert not broken, "\n".join(sorted(set(broken)))


@pytest.mark.parametrize(
    ("importer", "imported", "ok"),
    [
        ("hrli.runtime.simulate", "hrli.driver", False),
        ("hrli.runtime.play.server", "hrli.compiler.export", False),
        ("hrli.runtime.controller", "hrli.runtime.templates", True),
        ("hrli.runtime.events", "hrli.fileio", True),
        ("hrli.solver.templates", "hrli.compiler.product", False),
        ("hrli.compiler.export", "hrli.solver.game", True),
        ("hrli.compiler.product", "hrli.solver.templates", False),
        ("hrli.envs.ros", "hrli.runtime.controller", True),
        ("hrli.envs.ros", "hrli.driver", False),
        ("hrli.driver", "hrli.cli", False),
        ("hrli.cli", "hrli.driver", True),
        ("hrli.fileio", "hrli.errors", True),
        ("hrli.errors", "hrli.fileio", False),
        ("hrli.domains.overcooked_ai", "hrli.compiler.pddl", False),
        ("hrli.domains", "hrli.fileio", True),
    ],
)
def test_the_rule_itself(importer: str, imported: str, ok: bool) -> None:
    assert allowed(importer, imported) is ok


def test_the_scanner_sees_lazy_and_dynamic_imports(tmp_path: Path) -> None:
    src = tmp_path / "m.py"
    src.write_text(
        "import importlib\n"
        "def f():\n"
        "    from hrli.driver import compile_files\n"
        "    importlib.import_module('hrli.cli')\n"
        "from .templates import load_templates\n",
        encoding="utf-8",
    )
    seen = {t for t, _ in imports("hrli.runtime.m", src, frozenset({"hrli.runtime.templates"}))}
    assert {"hrli.driver", "hrli.cli", "hrli.runtime.templates"} <= seen
