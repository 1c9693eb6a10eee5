"""Bridges from hrli's runtime to simulators, robots and learners (package ``hrli.envs``).

* :mod:`hrli.envs.overcooked` — the robot in Overcooked-AI's own simulator
  (extra ``overcooked``; docs/overcooked-ai.md).
* :class:`TemplateEnv` (module :mod:`hrli.envs.aec`) — a PettingZoo AEC
  environment: the robot and the human take turns on the game of a templates
  file, with action masks from their templates (extra ``pettingzoo``).
* :mod:`hrli.envs.ros` — the ROS 2 node ``hrli_robot`` behind ``hrli ros``
  (extra ``ros``).

Each drives :class:`hrli.Controller` and reads nothing but the templates
contract: this package imports only ``hrli.runtime``, ``hrli.errors`` and
``hrli.fileio``.  Their third-party libraries are imported on first use, so
``import hrli.envs`` works without any extra; a missing extra raises
:class:`MissingExtra`, which names the ``pip install`` line.  See
docs/runtime.md, sections "PettingZoo" and "ROS 2".
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import TYPE_CHECKING, Any

from hrli.errors import HrliError

if TYPE_CHECKING:
    from hrli.envs.aec import TemplateEnv

__all__ = ["MissingExtra", "TemplateEnv", "require"]


class MissingExtra(HrliError):
    """A bridge's optional dependency is not installed (the message names the extra)."""

    def __init__(self, what: str, extra: str, cause: ImportError) -> None:
        super().__init__(f"{what} needs the '{extra}' extra: pip install 'hrli[{extra}]' "
                         f"({cause})")
        self.extra = extra


def require(module: str, extra: str, what: str) -> ModuleType:
    """Import ``module`` or raise :class:`MissingExtra` naming ``pip install 'hrli[extra]'``."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingExtra(what, extra, exc) from None


def __getattr__(name: str) -> Any:
    if name == "TemplateEnv":
        return importlib.import_module("hrli.envs.aec").TemplateEnv
    raise AttributeError(f"module 'hrli.envs' has no attribute {name!r}")
