"""``hrli play``: a person plays the human side in the browser against the adaptive robot.

The web page drives the reference runtime itself (hrli.runtime: the same
templates JSON, :class:`~hrli.runtime.robot.Robot` and
:class:`~hrli.runtime.feedback.FeedbackMonitor` as ``hrli simulate``); see
docs/play.md.  Entry points for the CLI: :func:`main_play`, :func:`main_replay`.

Names are imported lazily, so that ``hrli replay`` (which needs no web
server) works where starlette and uvicorn are not installed.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_WHERE = {
    "create_app": "hrli.runtime.play.app",
    "build_session": "hrli.runtime.play.server",
    "main_play": "hrli.runtime.play.server",
    "PlayError": "hrli.runtime.play.session",
    "PlaySession": "hrli.runtime.play.session",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'hrli.runtime.play' has no attribute {name!r}")
    return getattr(import_module(module), name)
