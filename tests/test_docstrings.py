"""Every public name of the hrli package has a docstring (the API reference, ``make docs``).

Public: a module none of whose path parts starts with ``_``, and in it every
class and function it defines (not the ones it imports) and every method or
property a public class defines itself, whose name has no leading ``_``.
The packages are those of ``[tool.setuptools] package-dir`` in
pyproject.toml (read by ``tools/apidocs.py``, which ``make docs`` runs), so a
new subpackage is walked without touching this test.

Modules of the optional extras (``play``, ``experiments``, the bridges) are
skipped only when importing them fails because their third-party package is
missing; the skip names the module and the package.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import sys
from types import ModuleType

import pytest
from conftest import ROOT

sys.path.insert(0, str(ROOT / "tools"))
from apidocs import package_dirs  # noqa: E402


def _module_names() -> list[str]:
    names: set[str] = set()
    for package, folder in package_dirs().items():
        names.add(package)
        for info in pkgutil.walk_packages([str(ROOT / folder)], prefix=package + "."):
            names.add(info.name)
    return sorted(n for n in names if not any(p.startswith("_") for p in n.split(".")))


MODULES = _module_names()


def _import(name: str) -> ModuleType:
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        missing = (exc.name or "").split(".")[0]
        if missing and missing != "hrli":
            pytest.skip(f"{name} needs the optional package {missing!r}, which is not installed")
        raise


def _undocumented(module: ModuleType) -> list[str]:
    name = module.__name__
    out = [] if (module.__doc__ or "").strip() else [name]
    for attr, obj in sorted(vars(module).items()):
        if attr.startswith("_") or getattr(obj, "__module__", None) != name:
            continue
        if inspect.isfunction(obj):
            if not (obj.__doc__ or "").strip():
                out.append(f"{name}.{attr}")
        elif inspect.isclass(obj):
            # A class's own docstring: dataclasses invent one from the signature.
            own = obj.__dict__.get("__doc__")
            if not (own or "").strip() or own.startswith(f"{obj.__name__}("):
                out.append(f"{name}.{attr}")
            for member, value in sorted(vars(obj).items()):
                if member.startswith("_"):
                    continue
                func = value.__func__ if isinstance(value, (staticmethod, classmethod)) else value
                func = func.fget if isinstance(func, property) else func
                if inspect.isfunction(func) and not (func.__doc__ or "").strip():
                    out.append(f"{name}.{attr}.{member}")
    return out


def test_the_walk_finds_the_package() -> None:
    # The walk itself must work: each stage's package and a few known modules.
    known = ("hrli", "hrli.compiler.task", "hrli.solver.registry", "hrli.runtime.controller")
    assert set(known) <= set(MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_public_names_have_docstrings(name: str) -> None:
    assert _undocumented(_import(name)) == []


def test_the_check_catches_a_missing_docstring() -> None:
    # The check can fail: an undocumented function, class and method are reported.
    module = ModuleType("hrli_probe", "A probe.")

    def public() -> None:
        pass

    class Thing:
        def method(self) -> None:
            pass

    for obj in (public, Thing):
        obj.__module__ = "hrli_probe"
        setattr(module, obj.__name__, obj)
    assert _undocumented(module) == [
        "hrli_probe.Thing",
        "hrli_probe.Thing.method",
        "hrli_probe.public",
    ]
