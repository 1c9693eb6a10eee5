"""Counting quantifiers: grounded as thresholds, equal to their expansion.

``∃ x1…xk. ⋀ P(xi) ∧ ⋀ xi ≠ xj`` ("at least k objects have P") and its
dual ``∀ x1…xk. ⋁ ¬P(xi) ∨ ⋁ xi = xj`` are grounded over the n objects
(:meth:`FormulaTable.at_least`), not over the n^k assignments.  Checked
here against two independent sources: counting the true atoms directly, and
the assignment-by-assignment expansion of the same quantifier.  The two
groundings must also simplify alike, since which ground actions exist
depends on it: after "never reached is false" the same conditions must
become constants and the same atoms must be top-level literals.
"""

from __future__ import annotations

import itertools

from hypothesis import given, settings
from hypothesis import strategies as st

from hrli.compiler.ground_formula import FALSE, TRUE, AtomTable, FormulaTable, Instantiator
from hrli.compiler.normalize import NF, NAnd, NEq, NLit, NOr, NQuant


@st.composite
def cases(draw: st.DrawFn) -> tuple[NF, int, list[str], bool, bool, bool]:
    """A counting quantifier, possibly inside a junction with another literal.

    With ``guarded`` each variable also has the static literal ``(t ?v)``:
    only objects of "type" t count.
    """
    n = draw(st.integers(0, 6))
    k = draw(st.integers(2, 4))
    universal = draw(st.booleans())
    negated = draw(st.booleans())  # φ is ¬p (¬q) when set; ∀ has ¬φ in its body
    names = [f"?v{i}#{i}" for i in range(k)]
    # The counted literal: (p ?v) or (q ?v a): one bound variable each.
    binary = draw(st.booleans())
    guarded = draw(st.booleans())  # a static literal (t ?v) per variable too
    parts: list[NF] = []
    for v in names:
        args = (v, "o0") if binary else (v,)
        parts.append(NLit("q" if binary else "p", args, negated != universal))
        if guarded:
            parts.append(NLit("t", (v,), universal))
    for a, b in itertools.combinations(names, 2):
        if draw(st.booleans()):
            a, b = b, a
        parts.append(NEq(a, b, not universal))
    order = draw(st.permutations(parts))
    body = NOr(tuple(order)) if universal else NAnd(tuple(order))
    f: NF = NQuant(universal, tuple((v, ("obj",)) for v in names), body)
    context = draw(st.sampled_from(["alone", "and", "or"]))
    if context != "alone" and n > 0:
        other = NLit("q" if binary else "p",
                     (f"o{draw(st.integers(0, n - 1))}",) + (("o0",) if binary else ()),
                     draw(st.booleans()))
        f = NAnd((other, f)) if context == "and" else NOr((other, f))
    return f, k, [f"o{i}" for i in range(n)], universal, negated, guarded


def _ground(f: NF, objects: list[str], atoms: AtomTable, thresholds: bool,
            typed: frozenset[str] = frozenset()) -> tuple[FormulaTable, int]:
    """``f`` grounded over ``objects``; the static ``(t o)`` holds for ``o`` in ``typed``."""
    table = FormulaTable()
    static_true = frozenset(("t", (o,)) for o in typed)
    inst = Instantiator(atoms, table, {"obj": tuple(objects)}, frozenset({"t"}), static_true)
    inst.count_thresholds = thresholds
    return table, inst.ground(f, {})


def _top(table: FormulaTable, node: int) -> tuple[set[int], set[int]]:
    pos, neg, _rest = table.top_literals(node)
    return set(pos), set(neg)


@settings(max_examples=150, deadline=None)
@given(cases(), st.data())
def test_a_counting_quantifier_means_its_expansion(
    case: tuple[NF, int, list[str], bool, bool, bool], data: st.DataObject
) -> None:
    f, k, objects, universal, negated, guarded = case
    typed = frozenset(data.draw(st.sets(st.sampled_from(objects))) if objects else ())
    atoms = AtomTable()
    counted_table, counted = _ground(f, objects, atoms, True, typed)
    expanded_table, expanded = _ground(f, objects, atoms, False, typed)
    n_atoms = len(atoms.atoms)
    quantifier = f if isinstance(f, NQuant) else f.parts[1]
    assert isinstance(quantifier, NQuant)
    probe = Instantiator(atoms, FormulaTable(), {"obj": tuple(objects)}, frozenset({"t"}),
                         frozenset())
    assert probe._counting(quantifier) is not None  # the threshold path is the one tested
    counted_atoms = [atoms.ids[a] for a in atoms.ids
                     if a[1][0] in objects and (a[0], a[1][1:]) in (("p", ()), ("q", ("o0",)))]
    for bits in itertools.product((False, True), repeat=n_atoms):
        def true(a: int, bits: tuple[bool, ...] = bits) -> bool:
            return bits[a]

        value = counted_table.evaluate(counted, true)
        assert value == expanded_table.evaluate(expanded, true)
        if f is quantifier:
            # The meaning, by counting: ∃ at least k literals hold; ∀ fewer than k fail.
            holds = sum(bits[a] != negated for a in counted_atoms
                        if not guarded or atoms.atoms[a][1][0] in typed)
            assert value == (holds >= k if not universal else holds < k)
    # "never reached is false" for a random set of atoms: the same constants
    # and the same top-level literals (what decides the ground actions).
    reached = data.draw(st.sets(st.integers(0, max(n_atoms - 1, 0))))

    def known(a: int) -> bool | None:
        return None if a in reached else False

    r_counted = counted_table.restrict(counted, known, {})
    r_expanded = expanded_table.restrict(expanded, known, {})
    for constant in (TRUE, FALSE):
        assert (r_counted == constant) == (r_expanded == constant)
    assert _top(counted_table, r_counted) == _top(expanded_table, r_expanded)
    assert _top(counted_table, counted) == _top(expanded_table, expanded)


def test_a_counting_quantifier_is_not_expanded() -> None:
    # 40 objects, three variables: 64,000 assignments expanded; a few hundred
    # nodes as a threshold (O(n·k²)).
    names = ["?x#1", "?y#2", "?z#3"]
    body = NOr(tuple(NLit("p", (v,), True) for v in names)
               + tuple(NEq(a, b) for a, b in itertools.combinations(names, 2)))
    f = NQuant(True, tuple((v, ("obj",)) for v in names), body)
    objects = [f"o{i}" for i in range(40)]
    table, _node = _ground(f, objects, AtomTable(), thresholds=True)
    assert len(table.kind) < 40 * 3 * 3 * 2
    expanded, _node = _ground(f, objects, AtomTable(), thresholds=False)
    assert len(expanded.kind) > 40 * 39 * 38 // 6  # one disjunction per 3-subset


def test_quantifiers_that_count_nothing_are_expanded() -> None:
    x, y = ("?x#1", ("obj",)), ("?y#2", ("obj",))
    lx, ly = NLit("p", ("?x#1",)), NLit("p", ("?y#2",))
    shapes: list[NF] = [
        NQuant(False, (x, y), NAnd((lx, ly))),  # not pairwise distinct
        NQuant(False, (x, y), NAnd((lx, NLit("r", ("?y#2",)), NEq("?x#1", "?y#2", True)))),
        NQuant(False, (x, y), NAnd((lx, ly, NEq("?x#1", "?y#2")))),  # equal, not distinct
        NQuant(False, (x, y), NAnd((lx, NLit("p", ("?y#2",), True),
                                    NEq("?x#1", "?y#2", True)))),  # mixed polarity
        NQuant(False, (x, ("?y#2", ("other",))), NAnd((lx, ly, NEq("?x#1", "?y#2", True)))),
    ]
    shapes.append(NQuant(False, (x, y), NAnd((lx, ly, NLit("r", ("?x#1",)), NLit("r", ("?y#2",)),
                                              NEq("?x#1", "?y#2", True)))))  # two fluents each
    for f in shapes:
        atoms = AtomTable()
        table = FormulaTable()
        inst = Instantiator(atoms, table, {"obj": ("a", "b", "c"), "other": ("a", "b")},
                            frozenset(), frozenset())
        assert isinstance(f, NQuant) and inst._counting(f) is None
