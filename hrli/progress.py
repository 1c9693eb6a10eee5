"""Progress on standard error, for the stages and loops that take more than a moment.

One switch for the whole process (:func:`configure`, set by the CLI from
``-q`` and ``--show-progress``): by default progress is shown only when
standard error is a terminal, so logs and pipes stay clean.  Nothing is drawn
for work that ends within :data:`DELAY` seconds.  The drawing is tqdm's
(README, "Dependencies, and why"); tqdm is imported only when a bar is
actually shown.

A neutral module, like :mod:`hrli.errors` and :mod:`hrli.fileio`: it
imports nothing from hrli, so the compiler, the driver and the runtime may
all use it.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

#: Seconds a stage or loop must last before anything is drawn.
DELAY = 1.0
#: How often a stage without a counter redraws its elapsed time.
TICK = 0.25

_mode: bool | None = None  # None: on a terminal only


def configure(enabled: bool | None) -> None:
    """``True`` always shows progress, ``False`` never, ``None`` only on a terminal."""
    global _mode
    _mode = enabled


def configured() -> bool | None:
    """The mode :func:`configure` set last (to restore it afterwards)."""
    return _mode


def enabled(override: bool | None = None) -> bool:
    """Whether progress is shown: ``override`` if given, else the configured mode."""
    choice = override if override is not None else _mode
    if choice is not None:
        return choice
    stream = sys.stderr
    return bool(getattr(stream, "isatty", lambda: False)())


class _Quiet:
    """What a bar is when progress is off: every call does nothing."""

    n = 0

    def update(self, n: int = 1) -> None:
        self.n += n

    def set_postfix_str(self, text: str, refresh: bool = True) -> None:
        pass

    def refresh(self) -> None:
        pass

    def close(self) -> None:
        pass


def bar(
    description: str,
    total: int | None = None,
    *,
    unit: str = "it",
    initial: int = 0,
    show: bool | None = None,
) -> Any:
    """A progress bar (or counter, without ``total``) on stderr; call ``update`` and ``close``.

    Returns a do-nothing object when progress is off.
    """
    if not enabled(show):
        quiet = _Quiet()
        quiet.n = initial
        return quiet
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        desc=description,
        unit=unit,
        unit_scale=total is None,
        delay=DELAY,
        file=sys.stderr,
        dynamic_ncols=True,
        leave=False,
    )


@contextmanager
def counting(
    description: str, total: int | None = None, *, unit: str = "it", show: bool | None = None
) -> Iterator[Any]:
    """:func:`bar` as a context manager that always closes the bar."""
    progress = bar(description, total, unit=unit, show=show)
    try:
        yield progress
    finally:
        progress.close()


@contextmanager
def stage(description: str, *, show: bool | None = None) -> Iterator[None]:
    """Show ``description`` with its elapsed time while the block runs (after :data:`DELAY`).

    For a stage that has no counter of its own (solving, writing, checking):
    a background thread redraws the elapsed time, since the work itself
    reports nothing.
    """
    if not enabled(show):
        yield
        return
    from tqdm import tqdm

    line = tqdm(
        total=None,
        desc=description,
        bar_format="{desc} {elapsed}",
        delay=DELAY,
        file=sys.stderr,
        leave=False,
    )
    done = threading.Event()
    begun = time.monotonic()

    def tick() -> None:
        # refresh() draws at once, so the delay is kept here.
        while not done.wait(TICK):
            if time.monotonic() - begun >= DELAY:
                line.refresh()

    ticker = threading.Thread(target=tick, name="hrli-progress", daemon=True)
    ticker.start()
    try:
        yield
    finally:
        done.set()
        ticker.join()
        line.close()
