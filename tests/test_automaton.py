"""The Spot stage: our DPA table accepts exactly the words Spot says satisfy φ.

The oracle is Spot's own word check (``spot.parse_word`` + ``intersects``) on
the original formula, independent of our table decoding.
"""

from __future__ import annotations

import random

import pytest

spot = pytest.importorskip("spot")

from hrli.compiler.automaton import (  # noqa: E402
    TranslationTimeout,
    start_translation,
    translate,
)
from hrli.compiler.ltl_text import to_spot  # noqa: E402
from hrli.compiler.model import LTL, LBinary, LConst, LProp, LUnary, TAtom  # noqa: E402
from hrli.compiler.task_query import proposition_name  # noqa: E402


def P(name: str, *args: str) -> LProp:
    return LProp(TAtom(name, args))


def G(f: LTL) -> LTL:
    return LUnary("G", f)


def F(f: LTL) -> LTL:
    return LUnary("F", f)


def X(f: LTL) -> LTL:
    return LUnary("X", f)


def B(op: str, a: LTL, b: LTL) -> LTL:
    return LBinary(op, a, b)


FORMULAS: list[tuple[LTL, tuple[str, ...]]] = [
    (G(F(B("&", P("adj"), P("major")))), ("adj", "major", "diag")),
    (B("U", P("blue", "c11"), G(P("adj"))), ("blue(c11)", "adj")),
    (B("&", G(F(P("a"))), F(G(LUnary("!", P("b"))))), ("a", "b")),
    (B("->", G(F(P("r"))), G(F(P("g")))), ("r", "g")),
    (B("W", P("a"), X(P("b"))), ("a", "b")),
    (B("M", P("a"), P("b")), ("a", "b")),
    (B("R", P("a"), P("b")), ("a", "b")),
    (B("xor", F(P("a")), G(P("b"))), ("a", "b")),
    (B("<->", G(F(P("a"))), F(G(P("b")))), ("a", "b")),
    (LConst(True), ("a",)),
    (LConst(False), ("a",)),
]


def _accepts(aut, props: tuple[str, ...], prefix: list[set[str]], cycle: list[set[str]]) -> bool:
    """Run the lasso through our table; accept iff the max priority on the loop is even."""

    def val(letter: set[str]) -> int:
        return sum(1 << i for i, p in enumerate(aut.propositions) if p in letter)

    q = aut.initial
    for letter in prefix:
        q = int(aut.delta[q, val(letter)])
    # Iterate the cycle until the automaton state at the cycle start repeats.
    seen: dict[int, int] = {}
    pri_runs: list[int] = []
    while q not in seen:
        seen[q] = len(pri_runs)
        best = -1
        for letter in cycle:
            v = val(letter)
            best = max(best, int(aut.priority[q, v]))
            q = int(aut.delta[q, v])
        pri_runs.append(best)
    return max(pri_runs[seen[q] :]) % 2 == 0


def _spot_accepts(
    text: str,
    props: tuple[str, ...],
    fresh: dict[str, str],
    prefix: list[set[str]],
    cycle: list[set[str]],
) -> bool:
    def letter(s: set[str]) -> str:
        return " & ".join(fresh[p] if p in s else f"!{fresh[p]}" for p in props) or "1"

    word = ";".join(letter(s) for s in prefix)
    w = (word + ";" if word else "") + "cycle{" + ";".join(letter(s) for s in cycle) + "}"
    return spot.translate(spot.formula(text)).intersects(spot.parse_word(w).as_automaton())


@pytest.mark.parametrize("index", range(len(FORMULAS)))
def test_table_agrees_with_spot_on_random_lassos(index: int) -> None:
    formula, props = FORMULAS[index]
    aut = translate(formula, props, timeout=30)
    assert aut.delta.shape == aut.priority.shape
    assert (aut.delta >= 0).all() and (aut.priority >= 0).all()
    fresh = {p: f"p{i}" for i, p in enumerate(props)}
    text = to_spot(formula, fresh)
    rng = random.Random(index)
    for _ in range(40):
        prefix = [{p for p in props if rng.random() < 0.5} for _ in range(rng.randint(0, 3))]
        cycle = [{p for p in props if rng.random() < 0.5} for _ in range(rng.randint(1, 3))]
        assert _accepts(aut, props, prefix, cycle) == _spot_accepts(
            text, props, fresh, prefix, cycle
        ), (prefix, cycle)


def test_priorities_are_compressed_and_transitions_cover_every_valuation() -> None:
    aut = translate(G(F(B("&", P("adj"), P("major")))), ("adj", "major", "diag"))
    # G F (adj & major) needs exactly one odd and one even priority.
    assert sorted({int(p) for p in aut.priority.ravel()}) in ([1, 2], [0, 1])
    # diag does not occur: Spot drops it.
    assert set(aut.propositions) == {"adj", "major"}
    covered = sorted(v for (src, _t, _p, _l, vals) in aut.edges if src == 0 for v in vals)
    assert covered == list(range(1 << len(aut.propositions)))


def test_proposition_names_are_canonical() -> None:
    assert proposition_name(TAtom("blue", ("c11", "c12"))) == "blue(c11,c12)"
    assert proposition_name(TAtom("adj", ())) == "adj"
    # and the Spot printer quotes exactly that name when not renaming
    assert to_spot(LUnary("G", P("blue", "c11", "c12"))) == 'G("blue(c11,c12)")'


def test_timeout_is_reported_as_a_user_error() -> None:
    # A formula Spot needs well over a millisecond for.
    big: LTL = P("a0")
    for i in range(1, 12):
        big = B("&", big, B("->", G(F(P(f"a{i}"))), G(F(P(f"b{i}")))))
    names = tuple([f"a{i}" for i in range(12)] + [f"b{i}" for i in range(1, 12)])
    pending = start_translation(big, names, timeout=0.001)
    with pytest.raises(TranslationTimeout, match="within"):
        pending.result()


def test_translation_runs_while_the_caller_works() -> None:
    """The time limit counts Spot's work from submission, in parallel with grounding:
    a caller busy for longer than the limit still gets a translation that took
    far less (a 5×5 gridworld grounds for over a minute on a loaded machine)."""
    import time

    pending = start_translation(G(F(P("a"))), ("a",), timeout=3.0)
    time.sleep(4.0)  # the caller grounds for longer than the limit
    aut = pending.result()
    assert aut.n_states == 1
