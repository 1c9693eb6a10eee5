"""LTL → deterministic parity automaton, through Spot, with a time limit.

The robot's formula is handed to Spot with its atoms renamed to fresh names
``p0, p1, …`` (DESIGN.md §3), so no user name can clash with Spot's operators.
Spot's ``translate(f, "parity max even", "deterministic", "complete",
"colored")`` gives a transition-based deterministic parity automaton (DPA) in
which every edge carries exactly one colour (Duret-Lutz et al., *From Spot 2.0
to Spot 2.10: What's New?*, CAV 2022, §3).  Priorities are then compressed
with ``reduce_parity`` (Carton & Maceiras's minimal colouring, as Spot
implements it).

Spot has no time limit of its own and some formulas take very long, so the
translation runs in a child process that is killed when ``timeout`` expires.
The child starts as soon as the task is parsed (:func:`start_translation`), so
its start-up overlaps grounding.

The result is a :class:`ParityAutomaton`: a dense table ``delta[q, v]`` /
``priority[q, v]`` over valuations ``v`` of the automaton's propositions
(bit *i* of ``v`` is proposition ``propositions[i]`` in **Spot's order**,
``aut.ap()``, which need not be the formula's order — DESIGN.md §4).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hrli.compiler.model import LTL, LBinary, LConst, LProp, LUnary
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
        return int(self.delta.shape[0])


def to_spot(formula: LTL, fresh: dict[str, str]) -> str:
    """Print an LTL AST in Spot syntax, leaves renamed through ``fresh``.

    ``fresh`` maps a proposition's canonical name (see
    :func:`hrli.compiler.task.propositions`) to its Spot name.
    """
    if isinstance(formula, LConst):
        return "1" if formula.value else "0"
    if isinstance(formula, LProp):
        return fresh[proposition_name(formula)]
    if isinstance(formula, LUnary):
        return f"{formula.op}({to_spot(formula.arg, fresh)})"
    if isinstance(formula, LBinary):
        return f"({to_spot(formula.left, fresh)}) {formula.op} ({to_spot(formula.right, fresh)})"
    raise InternalError(f"unknown LTL node {formula!r}")


def proposition_name(leaf: LProp) -> str:
    """Canonical name of an LTL leaf: ``adj`` or ``blue(c11)``."""
    atom = leaf.formula
    name = getattr(atom, "name", None)
    if name is None:
        raise InternalError(f"LTL leaf is not an atom: {atom!r}")
    args: tuple[str, ...] = getattr(atom, "args", ())
    return f"{name}({','.join(args)})" if args else str(name)


# The child process: reads a Spot formula on stdin, prints the DPA as JSON.
_CHILD = r"""
import json, sys
import spot
text = sys.stdin.read()
f = spot.formula(text)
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
    sys.exit(0)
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
print(json.dumps(out))
"""


class Translator:
    """A child process that imports Spot now and translates one formula later.

    Starting it before parsing lets Spot's start-up overlap parsing and
    grounding; :meth:`submit` hands it the formula and starts the clock of
    the time limit.  :meth:`close` kills a child that was never used.
    """

    def __init__(self) -> None:
        self.process = subprocess.Popen(
            [sys.executable, "-c", _CHILD, str(MAX_AUTOMATON_PROPOSITIONS)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        self.used = False

    def submit(
        self, formula: LTL, proposition_names: tuple[str, ...], timeout: float = 60.0
    ) -> PendingTranslation:
        """Translate ``formula``; the *i*-th proposition name becomes ``p<i>``."""
        if self.used:
            raise InternalError("a Translator translates one formula only")
        self.used = True
        fresh = {name: f"p{i}" for i, name in enumerate(proposition_names)}
        text = to_spot(formula, fresh)
        return PendingTranslation(self.process, text, {v: k for k, v in fresh.items()}, timeout)

    def close(self) -> None:
        if not self.used and self.process.poll() is None:
            self.process.kill()
            self.process.communicate()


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
        self.started = time.monotonic()
        # Hand the formula over now, so that Spot translates while the caller
        # grounds: the time limit runs from here, and a long grounding must
        # not eat it.  (A formula is far below a pipe's buffer: no blocking.)
        assert process.stdin is not None
        try:
            process.stdin.write(formula)
            process.stdin.close()
        except (BrokenPipeError, OSError):
            pass  # the child died; result() reports its exit status
        process.stdin = None

    def result(self) -> ParityAutomaton:
        remaining = max(self.timeout - (time.monotonic() - self.started), 0.01)
        try:
            out, err = self.process.communicate(timeout=remaining)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.communicate()
            raise TranslationTimeout(
                f"Spot did not translate the robot's LTL formula within {self.timeout:g} s "
                "(raise --ltl-timeout, or simplify the formula)"
            ) from None
        if self.process.returncode != 0:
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
    return Translator().submit(formula, proposition_names, timeout)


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
