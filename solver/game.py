"""Parity games and strategy templates as plain numpy data.

Conventions (written once, here, as oink's ``game.hpp`` does):

* Vertices are ``0 … n-1``.  ``owner[v]`` is ``ROBOT`` (0, player 0, the
  system, who wins a play iff the **largest** priority seen infinitely often
  is **even**) or ``HUMAN`` (1, the environment).  This is pgsolver's
  max-even convention and the paper's Section III-A.
* Successors are CSR arrays: the out-edges of ``v`` are the edge ids
  ``offsets[v] … offsets[v+1]-1`` and edge ``e`` goes from ``source[e]`` to
  ``targets[e]``.  An edge is identified by its id; parallel edges and
  self-loops are distinct edges (the runtime must know which action was
  taken).
* ``ids`` keeps the vertex names of an input file (pgsolver ids), so that
  output can speak of the user's vertices; for compiled games ``ids[v] == v``.

A template (Section III-B of the paper; Anand et al., *Synthesizing
permissive winning strategy templates for parity games*, CAV 2023) is three
sets of edges: ``unsafe`` (never take), ``co_live`` (take finitely often) and
``live_groups``: pairs (condition, edges) read as "if the vertex set
``conditions[condition]`` is visited infinitely often, then if a source of
``edges`` is visited infinitely often, some edge of ``edges`` is taken
infinitely often".  Condition sets are stored once and shared by index.

This module depends on numpy only: the solver is a parity-game library of its
own, like oink, and knows nothing of PDDL, LTL or Spot.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, overload

import numpy as np
import numpy.typing as npt

ROBOT = 0
HUMAN = 1

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True, eq=False)
class ParityGame:
    """A max-even parity game with CSR successor arrays.

    Build one with :meth:`from_edges`; the constructor only checks shapes.
    """

    owner: npt.NDArray[np.int8]
    priority: IntArray
    offsets: IntArray
    targets: IntArray
    initial: int = 0
    ids: IntArray | None = None
    names: tuple[str, ...] | None = None
    _source: IntArray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        n = len(self.owner)
        if len(self.priority) != n or len(self.offsets) != n + 1:
            raise ValueError("owner, priority and offsets disagree on the number of vertices")
        if int(self.offsets[-1]) != len(self.targets):
            raise ValueError("offsets[-1] must equal the number of edges")
        if n and not 0 <= self.initial < n:
            raise ValueError("initial vertex out of range")

    @property
    def n(self) -> int:
        """Number of vertices."""
        return len(self.owner)

    @property
    def m(self) -> int:
        """Number of edges."""
        return len(self.targets)

    @property
    def source(self) -> IntArray:
        """``source[e]``: the vertex edge ``e`` leaves (computed once)."""
        if self._source is None:
            src = np.repeat(np.arange(self.n, dtype=np.int64), np.diff(self.offsets))
            object.__setattr__(self, "_source", src)
            return src
        return self._source

    def successors(self, v: int) -> IntArray:
        """The targets of the edges leaving vertex ``v``."""
        return self.targets[self.offsets[v] : self.offsets[v + 1]]

    def out_edges(self, v: int) -> range:
        """The edge ids leaving vertex ``v``."""
        return range(int(self.offsets[v]), int(self.offsets[v + 1]))

    def vertex_id(self, v: int) -> int:
        """The name of vertex ``v`` in the input file (``v`` itself for compiled games)."""
        return int(self.ids[v]) if self.ids is not None else v

    @classmethod
    def from_edges(
        cls,
        owner: npt.ArrayLike,
        priority: npt.ArrayLike,
        sources: npt.ArrayLike,
        targets: npt.ArrayLike,
        initial: int = 0,
        ids: npt.ArrayLike | None = None,
        names: tuple[str, ...] | None = None,
    ) -> ParityGame:
        """Build the CSR form from an edge list.

        Edges are stably sorted by source, so edges of one vertex keep the
        order in which they were given (edge ids are then deterministic).
        """
        own = np.asarray(owner, dtype=np.int8)
        pri = np.asarray(priority, dtype=np.int64)
        src = np.asarray(sources, dtype=np.int64)
        tgt = np.asarray(targets, dtype=np.int64)
        n = len(own)
        order = np.argsort(src, kind="stable")
        src, tgt = src[order], tgt[order]
        counts = np.bincount(src, minlength=n)
        offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(counts, out=offsets[1:])
        id_arr = None if ids is None else np.asarray(ids, dtype=np.int64)
        return cls(own, pri, offsets, tgt, initial, id_arr, names, src)


def priority_ranks(priority: npt.ArrayLike) -> IntArray:
    """Renumber priorities onto small integers, keeping their order and parity.

    A parity game's winner, and every step of the template construction,
    depend on priorities only through comparisons and parities, so the map
    ``p ↦ rank`` (strictly increasing, ``rank ≡ p mod 2``) changes nothing but
    the cost of loops over priority values: ranks stay below ``2n + 2``
    however large the numbers in a file are.  Priorities 0 and 1 keep their
    value and the smallest rank is otherwise at least 2, so that recolouring a
    vertex to 0 (as :func:`hrli.solver.templates.template_constraints` does)
    still gives a priority below every rank.
    """
    pri = np.asarray(priority, dtype=np.int64)
    if pri.size == 0:
        return pri.copy()
    low, high = int(pri.min()), int(pri.max())
    table: IntArray | None = None
    if low >= 0 and high < max(4 * pri.size, 1 << 16):
        # Small values (every compiled game, most files): the distinct
        # values by counting, O(n + max), where np.unique sorts.
        values = np.flatnonzero(np.bincount(pri, minlength=high + 1))
        table = np.zeros(high + 1, dtype=np.int64)
    else:
        values, inverse = np.unique(pri, return_inverse=True)
    parity = values % 2
    first = int(values[0]) if values[0] < 2 else 2 + int(parity[0])
    # The next rank is the next integer of the right parity: +1 on a parity
    # change, +2 between two distinct priorities of the same parity.
    steps = np.where(parity[1:] != parity[:-1], 1, 2)
    ranks = np.empty(values.size, dtype=np.int64)
    ranks[0] = first
    np.cumsum(steps, out=ranks[1:])
    ranks[1:] += first
    if table is not None:
        table[values] = ranks
        return table[pri]
    return ranks[inverse.reshape(-1)]


class Ids(Sequence[int]):
    """A sorted run of vertex or edge ids, held as one read-only numpy array.

    It reads as the tuple of its ids (``len``, indexing, slicing, iteration
    and ``list()`` give Python ints; ``==`` and ``<`` compare as tuples do,
    with ``Ids`` and with tuples; the hash is the tuple's), but costs 4 or 8
    bytes per id instead of a Python int each, and ``np.asarray(ids)`` is the
    array itself.  A template of a large game has millions of ids.
    """

    __slots__ = ("_array", "_hash")

    def __init__(self, values: npt.ArrayLike = ()) -> None:
        array = np.asarray(values)
        if array.dtype.kind not in "iu":
            array = array.astype(np.int64)
        array = array.reshape(-1).view()
        array.flags.writeable = False
        self._array = array
        self._hash: int | None = None

    def __len__(self) -> int:
        return int(self._array.size)

    @overload
    def __getitem__(self, index: int) -> int: ...
    @overload
    def __getitem__(self, index: slice) -> Ids: ...
    def __getitem__(self, index: int | slice) -> int | Ids:
        if isinstance(index, slice):
            return Ids(self._array[index])
        return int(self._array[index])

    def __iter__(self) -> Iterator[int]:
        return iter(self._array.tolist())

    def __contains__(self, value: object) -> bool:
        return isinstance(value, (int, np.integer)) and bool((self._array == value).any())

    def __array__(
        self, dtype: npt.DTypeLike | None = None, copy: bool | None = None
    ) -> npt.NDArray[Any]:
        if dtype is None or np.dtype(dtype) == self._array.dtype:
            return self._array.copy() if copy else self._array
        return self._array.astype(dtype)

    def _order(self, other: object) -> int | None:
        """-1, 0 or 1 as the tuples compare; None if ``other`` is not a run of ids."""
        if isinstance(other, Ids):
            b = other._array
        elif isinstance(other, tuple) and all(isinstance(x, (int, np.integer)) for x in other):
            b = np.asarray(other, dtype=np.int64)
        else:
            return None
        a = self._array
        k = min(a.size, b.size)
        differ = np.flatnonzero(a[:k] != b[:k])
        if differ.size:
            i = int(differ[0])
            return -1 if a[i] < b[i] else 1
        return (a.size > b.size) - (a.size < b.size)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Ids) and other._array.size != self._array.size:
            return False
        order = self._order(other)
        return NotImplemented if order is None else order == 0

    def __lt__(self, other: object) -> bool:
        order = self._order(other)
        return NotImplemented if order is None else order < 0

    def __le__(self, other: object) -> bool:
        order = self._order(other)
        return NotImplemented if order is None else order <= 0

    def __gt__(self, other: object) -> bool:
        order = self._order(other)
        return NotImplemented if order is None else order > 0

    def __ge__(self, other: object) -> bool:
        order = self._order(other)
        return NotImplemented if order is None else order >= 0

    def __hash__(self) -> int:
        if self._hash is None:
            self._hash = hash(tuple(self._array.tolist()))
        return self._hash

    def __reduce__(self) -> tuple[type[Ids], tuple[npt.NDArray[Any]]]:
        return (Ids, (np.array(self._array),))

    def __repr__(self) -> str:
        return f"Ids({self._array.tolist()!r})"


@dataclass(frozen=True)
class LiveGroup:
    """A conditional live group: ``condition`` indexes the shared condition sets."""

    condition: int
    edges: Ids


@dataclass(frozen=True)
class Template:
    """Unsafe, co-live and conditional live-group constraints of one player.

    Edge ids are sorted; live groups are sorted by (condition, edges), so two
    templates with the same content compare equal and serialise identically.
    """

    unsafe: Ids = Ids()
    co_live: Ids = Ids()
    live_groups: tuple[LiveGroup, ...] = ()


@dataclass(frozen=True)
class TemplatePair:
    """The result of template synthesis (Prop. 2 of the paper).

    ``cooperative`` is the cooperative winning region (both players working
    for the robot's objective), ``robot_wins`` the zero-sum winning region of
    the robot, ``conditions`` the condition vertex sets the live groups of
    both templates refer to (each sorted :class:`Ids` of vertices; the
    unconditional case is the set of all vertices).
    """

    cooperative: BoolArray
    robot_wins: BoolArray
    robot: Template
    human: Template
    conditions: tuple[Ids, ...] = ()
