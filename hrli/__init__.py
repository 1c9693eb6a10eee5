"""hrli: human-robot logical interaction.

Compiles a PDDL domain and an LTL task into a two-player parity game and
synthesises the permissive strategy-template pair (Π_r, Π_h) of Prop. 2 of
Gitelson, Nayak, Raha and Schmuck, *Maximal Adaptation, Minimal Guidance*,
and runs the adaptive robot with its tunable feedback of Section IV-C.

    >>> import hrli
    >>> result = hrli.compile("domain.pddl", "problem.pddl", "task.ltl")  # doctest: +SKIP
    >>> ctrl = hrli.Controller(hrli.load("templates.json"), alpha=0.05, seed=1)  # doctest: +SKIP

The names below are imported on first use, so ``import hrli`` stays cheap.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

if TYPE_CHECKING:
    from hrli.driver import CompileOptions, CompileResult
    from hrli.errors import HrliError
    from hrli.runtime.controller import (
        Controller,
        Move,
        NotYourTurn,
        TurnFeedback,
        Violation,
        load,
    )
    from hrli.runtime.templates import Templates
    from hrli.runtime.tracker import ActionNotAvailable

#: public name -> the module that defines it (imported lazily by ``__getattr__``)
_LAZY = {
    "Controller": "hrli.runtime.controller",
    "Move": "hrli.runtime.controller",
    "NotYourTurn": "hrli.runtime.controller",
    "TurnFeedback": "hrli.runtime.controller",
    "Violation": "hrli.runtime.controller",
    "load": "hrli.runtime.controller",
    "Templates": "hrli.runtime.templates",
    "ActionNotAvailable": "hrli.runtime.tracker",
    "HrliError": "hrli.errors",
    "CompileResult": "hrli.driver",
    "CompileOptions": "hrli.driver",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'hrli' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def compile(*paths: str, **options: Any) -> CompileResult:  # noqa: A001 - the library's verb
    """Run the whole pipeline on files; see :func:`hrli.driver.compile_files`.

    ``paths``: the domain and problem (or one file with both) and the task;
    ``objective`` (``"robot"``, or ``"human"`` with roles swapped) and the
    options of :class:`hrli.driver.CompileOptions` as keywords.
    """
    from hrli.driver import compile_files

    return compile_files(*paths, **options)


def compile_text(
    domain: str, problem: str | None, task: str, **options: Any
) -> CompileResult:
    """:func:`compile` on strings; errors name ``<domain>``, ``<problem>``, ``<task>``.

    See :func:`hrli.driver.compile_text` (``names`` renames the three texts).
    """
    from hrli.driver import compile_text as compile_strings

    return compile_strings(domain, problem, task, **options)


def compile_up(problem: Any, task: str, **options: Any) -> CompileResult:
    """Compile a unified-planning ``Problem`` with a task text (:func:`hrli.driver.compile_up`)."""
    from hrli.driver import compile_up as compile_problem

    return compile_problem(problem, task, **options)


__all__ = [
    "ActionNotAvailable",
    "CompileOptions",
    "CompileResult",
    "Controller",
    "HrliError",
    "Move",
    "NotYourTurn",
    "Templates",
    "TurnFeedback",
    "Violation",
    "__version__",
    "compile",
    "compile_text",
    "compile_up",
    "load",
]
