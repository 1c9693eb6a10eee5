"""LTL → deterministic parity automaton, through Spot, with a time limit.

The robot's formula is handed to Spot with its atoms renamed to fresh names
``p0, p1, …`` (docs/architecture.md §4), so no user name can clash with Spot's operators.
Spot's ``translate(f, "parity max even", "deterministic", "complete",
"colored")`` gives a transition-based deterministic parity automaton (DPA) in
which every edge carries exactly one colour (Duret-Lutz et al., *From Spot 2.0
to Spot 2.10: What's New?*, CAV 2022, §3).  Priorities are then compressed
with ``reduce_parity`` (Carton & Maceiras's minimal colouring, as Spot
implements it).

Spot has no time limit of its own and some formulas take very long, so the
translation runs in a child process that ends when ``timeout`` seconds of
*translation* have passed (grounding, which runs meanwhile in the parent,
does not count).  The child starts before parsing, so Spot's start-up
overlaps the front end, and gets the formula as soon as the task is parsed,
so translation overlaps grounding.  It dies with hrli, however hrli ends.

The result is a :class:`ParityAutomaton`: a dense table ``delta[q, v]`` /
``priority[q, v]`` over valuations ``v`` of the automaton's propositions
(bit *i* of ``v`` is proposition ``propositions[i]`` in **Spot's order**,
``aut.ap()``, which need not be the formula's order — docs/architecture.md §5).
"""

from __future__ import annotations

import atexit
import json
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hrli.compiler.ltl_text import to_spot
from hrli.compiler.model import LTL
from hrli.errors import HrliError, InternalError

#: Most propositions a dense valuation table will hold (2**16 columns).
MAX_AUTOMATON_PROPOSITIONS = 16


_FRESH = re.compile(r"\bp\d+\b")


class TranslationTimeout(HrliError):
    """Spot did not finish translating the formula in time."""


@dataclass(frozen=True, eq=False)
class ParityAutomaton:
    """A complete deterministic parity automaton (max-even, transition-based).

    ``propositions`` are the *task* proposition names in Spot's order;
    ``delta[q, v]`` and ``priority[q, v]`` give the successor and priority of
    the unique transition from ``q`` on valuation ``v``; ``edges`` keeps
    Spot's own transitions (source, target, priority, label text, valuations)
    for export.
    """

    propositions: tuple[str, ...]
    initial: int
    delta: npt.NDArray[np.int64]
    priority: npt.NDArray[np.int64]
    edges: tuple[tuple[int, int, int, str, tuple[int, ...]], ...]
    formula: str

    @property
    def n_states(self) -> int:
        """Number of automaton states (rows of ``delta``)."""
        return int(self.delta.shape[0])


# The child process.  It must never outlive hrli: on Linux the kernel kills
# it when its parent dies (PR_SET_PDEATHSIG, which also covers SIGKILL); and
# it reads the formula as one line of JSON but keeps stdin open, so a
# watcher thread sees end-of-file when the parent closes the pipe or dies
# (the portable fallback).  The time limit runs in the child from the moment
# it has the formula, so it measures translation only: SIGALRM's default
# action ends the process even inside Spot's C++ code.
_CHILD = r"""
import json, os, signal, sys, threading
if sys.platform.startswith("linux"):
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except Exception:
        pass
if os.getppid() != int(sys.argv[2]):
    os._exit(1)  # the parent died before PR_SET_PDEATHSIG took effect
signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what Ctrl-C means
import spot
line = sys.stdin.readline()
if not line:
    os._exit(1)
job = json.loads(line)
def watch():
    sys.stdin.read()
    os._exit(1)
threading.Thread(target=watch, daemon=True).start()
signal.signal(signal.SIGALRM, signal.SIG_DFL)
signal.setitimer(signal.ITIMER_REAL, job["timeout"])
f = spot.formula(job["formula"])
aut = spot.translate(f, "parity max even", "deterministic", "complete", "colored")
aut = spot.reduce_parity(aut, True)
ok, is_max, is_odd = aut.acc().is_parity(True)
out = {"parity": bool(ok), "max": bool(is_max), "odd": bool(is_odd),
       "deterministic": bool(spot.is_deterministic(aut)),
       "complete": bool(spot.is_complete(aut)),
       "ap": [str(p) for p in aut.ap()], "states": aut.num_states(),
       "initial": aut.get_init_state_number(), "edges": []}
bdict = aut.get_dict()
aps = list(aut.ap())
k = len(aps)
if k > int(sys.argv[1]):
    print(json.dumps({"error": f"too many propositions ({k})"}))
    sys.stdout.flush()
    os._exit(0)
vars_ = [bdict.varnum(p) for p in aps]
import buddy
for e in aut.edges():
    marks = list(e.acc.sets())
    vals = []
    for v in range(1 << k):
        cube = buddy.bddtrue
        for i, var in enumerate(vars_):
            lit = buddy.bdd_ithvar(var) if (v >> i) & 1 else buddy.bdd_nithvar(var)
            cube = cube & lit
        if (cube & e.cond) != buddy.bddfalse:
            vals.append(v)
    out["edges"].append([e.src, e.dst, marks, spot.bdd_format_formula(bdict, e.cond), vals])
sys.stdout.write(json.dumps(out))
sys.stdout.flush()
os._exit(0)
"""

#: Children not yet reaped, killed at interpreter exit whatever the path.
_LIVE: set[subprocess.Popen[str]] = set()


def _kill(process: subprocess.Popen[str]) -> None:
    if process.poll() is None:
        process.kill()
    try:
        process.wait(timeout=5)
    except subprocess.TimeoutExpired:  # pragma: no cover - a kill not delivered
        pass
    for stream in (process.stdin, process.stdout, process.stderr):
        if stream is not None:
            try:
                stream.close()
            except OSError:
                pass
    _LIVE.discard(process)


@atexit.register
def _kill_all() -> None:
    for process in list(_LIVE):
        _kill(process)


def check_timeout(seconds: float) -> float:
    """A time limit must be a finite positive number of seconds."""
    if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and seconds > 0):
        raise HrliError(f"the LTL time limit must be a positive number of seconds, not {seconds}")
    return float(seconds)


class Translator:
    """A child process that imports Spot now and translates one formula later.

    Starting it before parsing lets Spot's start-up overlap parsing;
    :meth:`submit` sends the formula at once, so translation overlaps
    grounding, and the time limit counts from when the child has it.  Use it
    as a context manager (or call :meth:`close`): the child is killed on every
    way out, including errors, Ctrl-C and SIGTERM (which the CLI turns into an
    exception).  Should hrli itself be killed, the child dies with it.
    """

    def __init__(self) -> None:
        self.process = subprocess.Popen(
            [sys.executable, "-c", _CHILD, str(MAX_AUTOMATON_PROPOSITIONS), str(os.getpid())],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        _LIVE.add(self.process)
        self.used = False

    def __enter__(self) -> Translator:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def submit(
        self, formula: LTL, proposition_names: tuple[str, ...], timeout: float = 60.0
    ) -> PendingTranslation:
        """Translate ``formula``; the *i*-th proposition name becomes ``p<i>``."""
        if self.used:
            raise InternalError("a Translator translates one formula only")
        timeout = check_timeout(timeout)
        self.used = True
        fresh = {name: f"p{i}" for i, name in enumerate(proposition_names)}
        text = to_spot(formula, fresh)
        pending = PendingTranslation(self.process, text, {v: k for k, v in fresh.items()}, timeout)
        line = json.dumps({"formula": text, "timeout": timeout}) + "\n"
        # A thread, so that a formula larger than the pipe's buffer does not
        # block grounding while the child is still importing Spot.
        threading.Thread(target=_send, args=(self.process, line), daemon=True).start()
        return pending

    def close(self) -> None:
        """Kill the child unless its result has been collected."""
        _kill(self.process)


def _send(process: subprocess.Popen[str], line: str) -> None:
    try:
        assert process.stdin is not None
        process.stdin.write(line)
        process.stdin.flush()
    except (OSError, ValueError):
        pass  # the child is gone; result() reports how it ended


class PendingTranslation:
    """A translation running in a child process; :meth:`result` waits for it."""

    def __init__(
        self,
        process: subprocess.Popen[str],
        formula: str,
        fresh_to_name: dict[str, str],
        timeout: float,
    ) -> None:
        self.process = process
        self.formula = formula
        self.fresh_to_name = fresh_to_name
        self.timeout = timeout
        self.submitted = time.monotonic()

    def _timed_out(self) -> TranslationTimeout:
        return TranslationTimeout(
            f"Spot did not translate the robot's LTL formula within {self.timeout:g} s "
            "(raise --ltl-timeout, or simplify the formula)"
        )

    def result(self) -> ParityAutomaton:
        """Wait for Spot and decode its automaton; a timeout or a failure raises :class:`HrliError`.
        """
        process = self.process
        # The child enforces the limit itself (SIGALRM from when it read the
        # formula); the parent only guards against a child that cannot run,
        # with a margin for Spot's start-up.
        margin = self.timeout + 30.0 - (time.monotonic() - self.submitted)
        stdin, process.stdin = process.stdin, None  # keep the watched pipe open
        try:
            out, err = process.communicate(timeout=max(margin, 1.0))
        except subprocess.TimeoutExpired:
            raise self._timed_out() from None
        finally:
            process.stdin = stdin
            _kill(process)
        if process.returncode == -signal.SIGALRM:
            raise self._timed_out()
        if process.returncode != 0:
            last = err.strip().splitlines()[-1] if err.strip() else "no message"
            raise HrliError(f"Spot failed to translate the LTL formula: {last}")
        return _decode(json.loads(out), self.fresh_to_name, self.formula)


def start_translation(
    formula: LTL, proposition_names: tuple[str, ...], timeout: float = 60.0
) -> PendingTranslation:
    """Start translating ``formula``; propositions are renamed ``p0, p1, …``.

    ``proposition_names`` fixes the fresh names: the *i*-th proposition of
    the task becomes ``p<i>``.
    """
    translator = Translator()
    try:
        return translator.submit(formula, proposition_names, timeout)
    except BaseException:
        translator.close()
        raise


def translate(
    formula: LTL, proposition_names: tuple[str, ...], timeout: float = 60.0
) -> ParityAutomaton:
    """Translate and wait (see :func:`start_translation`)."""
    return start_translation(formula, proposition_names, timeout).result()


def _decode(data: dict, fresh_to_name: dict[str, str], formula: str) -> ParityAutomaton:
    if "error" in data:
        raise HrliError(
            f"the robot's LTL formula uses {data['error']}; at most "
            f"{MAX_AUTOMATON_PROPOSITIONS} propositions are supported"
        )
    # These are Spot's promises for the options we pass; check, don't assume.
    for key in ("parity", "max", "deterministic", "complete"):
        if not data[key]:
            raise InternalError(f"Spot returned an automaton that is not {key}")
    odd = data["odd"]
    props = tuple(fresh_to_name[p] for p in data["ap"])
    n, k = int(data["states"]), len(props)
    delta = np.full((n, 1 << k), -1, dtype=np.int64)
    priority = np.full((n, 1 << k), -1, dtype=np.int64)
    edges = []
    for src, dst, marks, label, vals in data["edges"]:
        if len(marks) != 1:
            raise InternalError("Spot returned a transition that is not coloured")
        # "parity max odd" (possible after reduce_parity) shifts by one to max-even.
        pri = marks[0] + 1 if odd else marks[0]
        for v in vals:
            if delta[src, v] != -1:
                raise InternalError("Spot returned a non-deterministic automaton")
            delta[src, v] = dst
            priority[src, v] = pri
        # One pass with word boundaries, so "p1" never rewrites inside "p10".
        label_text = _FRESH.sub(lambda m: fresh_to_name.get(m.group(0), m.group(0)), label)
        edges.append((int(src), int(dst), int(pri), label_text, tuple(int(v) for v in vals)))
    if (delta < 0).any():
        raise InternalError("Spot returned an incomplete automaton")
    edges.sort(key=lambda e: (e[0], e[4]))
    return ParityAutomaton(props, int(data["initial"]), delta, priority, tuple(edges), formula)
