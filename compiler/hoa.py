"""Read a game in HOA format (as Spot writes games) into a :class:`ParityGame`.

A HOA game is an ω-automaton whose states carry ``spot-state-player``: 1 is
the player who must satisfy the acceptance condition (here the robot,
player 0 of hrli), 0 the other.  Labels and letters do not matter for the
game; only states, edges and acceptance marks do.  Spot's parser does the
reading, so aliases, implicit labels and every HOA acceptance condition are
understood as Spot understands them.

Acceptance is turned into max-even priorities on edges:

* ``t`` / ``f``: every edge gets priority 0 (always won) / 1 (never won);
* ``Inf(0)`` (Büchi) and ``Fin(0)`` (co-Büchi): priorities 2/1 and 1/0;
* any parity condition: ``change_parity`` to max-even, then
  ``colorize_parity`` so that every edge has exactly one colour (an edge with
  several marks keeps the one that decides, per the parity semantics);
* anything else: Spot's ACD transform to a parity automaton (Casares et al.,
  *The Alternating Cycle Decomposition*, ICALP 2021), with players carried
  over through the original-state map.

hrli's games have priorities on vertices.  When all edges leaving a state
share one priority, that priority goes on the state; otherwise every edge
u → v with priority p is split into u → (u,v,p) → v, the middle vertex
(owned by u's owner, one successor) carrying p and u carrying 0, which
preserves the maximum priority of every cycle.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from hrli.errors import GameFormatError, SourcePos, byte_position, utf8_message
from hrli.solver.game import HUMAN, ROBOT, ParityGame

_POS = re.compile(r":(\d+)\.(\d+)(?:-\d+(?:\.\d+)?)?:\s*(.*)")


#: Largest HOA file read (Spot keeps the whole automaton in memory).
MAX_HOA_BYTES = 1 << 30

_HOA_TOKEN = re.compile(
    r"""(?P<comment>/\*)
      | (?P<str>"(?:[^"\\]|\\.)*"?)
      | (?P<marker>--(?:BODY|END|ABORT)--)
      | (?P<header>[A-Za-z_][A-Za-z0-9_-]*:)
      | (?P<int>[0-9]+)
      | (?P<open>[\[{])
      | (?P<close>[\]}])
      | (?P<amp>&)
      | (?P<other>[^\s"/\[\]{}&0-9A-Za-z_-]+|[/A-Za-z_-][A-Za-z0-9_-]*)""",
    re.VERBOSE,
)


def read_hoa_game(path: str) -> ParityGame:
    """Parse ``path`` (HOA v1 with ``spot-state-player``) into a max-even game.

    The file is read once (a regular file of at most :data:`MAX_HOA_BYTES`)
    and checked by :func:`check_hoa_text` before Spot sees it, so that no
    number in it can make Spot allocate more than the file describes.
    """
    import spot  # the solver itself never needs Spot; only this reader does

    from hrli.fileio import read_regular

    data = read_regular(path, limit=MAX_HOA_BYTES, what="game file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        pos, line = byte_position(path, data, exc.start)
        raise GameFormatError(utf8_message(data, exc), pos, source_line=line) from None
    check_hoa_text(text, path)
    try:
        # Spot reads a string with a newline as the automaton's text.
        aut = spot.automaton(text if text.endswith("\n") else text + "\n")
    except (RuntimeError, SyntaxError) as exc:
        raise _parse_error(path, str(exc)) from None
    if not aut.is_existential():
        raise GameFormatError(
            "universal branching: a game has one successor per move", SourcePos(path, 1, 1)
        )
    if aut.num_states() == 0:
        raise GameFormatError("the game has no states", SourcePos(path, 1, 1))
    try:
        players = [bool(p) for p in spot.get_state_players(aut)]
    except RuntimeError:
        raise GameFormatError(
            "missing 'spot-state-player': a HOA game must say which player owns each state "
            "(1 = the robot, who must satisfy the acceptance condition)",
            SourcePos(path, 1, 1),
        ) from None
    if len(players) != aut.num_states():
        raise GameFormatError(
            "'spot-state-player' does not list every state", SourcePos(path, 1, 1)
        )
    init = aut.get_init_state_number()

    edges, players = _edge_priorities(aut, players, spot)
    n = len(players)
    owner = np.array([ROBOT if p else HUMAN for p in players], dtype=np.int8)
    per_state: dict[int, set[int]] = {}
    for src, _dst, pri in edges:
        per_state.setdefault(src, set()).add(pri)
    dead = [s for s in range(n) if s not in per_state]
    if dead:
        raise GameFormatError(
            f"state {dead[0]} has no outgoing edge (a dead end); "
            "every state of a game needs a move",
            SourcePos(path, 1, 1),
        )
    if all(len(ps) == 1 for ps in per_state.values()):
        state_priority = [next(iter(per_state[s])) for s in range(n)]
        return ParityGame.from_edges(
            owner,
            state_priority,
            [e[0] for e in edges],
            [e[1] for e in edges],
            init,
            names=_names(aut, n),
        )
    # Split edges: vertex ids 0..n-1 are the states, then one vertex per edge.
    own = [int(o) for o in owner]
    split_pri: list[int] = [0] * n
    srcs: list[int] = []
    dsts: list[int] = []
    names_l: list[str | None] = list(_names(aut, n) or [None] * n)
    for k, (s, d, p) in enumerate(edges):
        mid = n + k
        own.append(int(owner[s]))
        split_pri.append(p)
        names_l.append(f"{s}->{d}")
        srcs += [s, mid]
        dsts += [mid, d]
    return ParityGame.from_edges(
        own, split_pri, srcs, dsts, init, names=tuple(x or "" for x in names_l)
    )


def check_hoa_text(text: str, path: str) -> None:
    """Refuse what is not a HOA game before Spot allocates anything for it.

    * The first token must be ``HOA:``: Spot also reads pgsolver, LBTT and
      never-claim text, and would answer for a different game than the one
      the user named.
    * A game has no dead end, so every state has a ``State:`` section with its
      moves: ``States: N`` may not claim more states than there are sections,
      and no state number (section, destination, ``Start:``) may reach the
      number of sections.  Spot allocates for the largest number it reads, so
      such a number is refused here when it also exceeds the file's length
      (smaller ones cost little, and Spot's parser and the dead-end check
      report them in file order).  What Spot allocates is then bounded by a
      constant times the file's size.
    * ``AP: N`` may not claim more propositions than it names.
    * ``&`` between destinations (universal branching) has no meaning in a
      game.
    """

    def fail(message: str, offset: int, hint: str | None = None) -> GameFormatError:
        line = text.count("\n", 0, offset) + 1
        start = text.rfind("\n", 0, offset) + 1
        end = text.find("\n", offset)
        return GameFormatError(
            message,
            SourcePos(path, line, offset - start + 1),
            source_line=text[start : end if end >= 0 else len(text)],
            hint=hint,
        )

    pos, first = 0, True
    section = "header"
    claim: tuple[int, int] | None = None
    numbers: list[tuple[int, int]] = []  # (state number, offset) outside [...] and {...}
    sections = 0
    ap_claim: tuple[int, int] | None = None
    ap_names = 0
    depth = 0
    expect: str | None = None  # the header whose numbers come next
    while True:
        m = _HOA_TOKEN.search(text, pos)
        if m is None:
            break
        kind, token, pos = m.lastgroup, m.group(), m.end()
        if kind == "comment":
            pos = _skip_comment(text, m.start())
            if pos < 0:
                raise fail("unterminated comment", m.start())
            continue
        if first:
            first = False
            if token != "HOA:":
                raise fail(
                    "not a HOA file: it must start with 'HOA:'",
                    m.start(),
                    hint="a pgsolver game is read with --format pg (or --format auto)",
                )
            continue
        if kind == "marker":
            if token == "--BODY--" and section == "header":
                section, expect = "body", None
                continue
            break
        if depth and kind not in ("open", "close"):
            continue
        if kind == "open":
            depth += 1
        elif kind == "close":
            depth = max(depth - 1, 0)
        elif kind == "header":
            expect = token
            if section == "body" and token == "State:":
                sections += 1
        elif kind == "amp" and (section == "body" or expect == "Start:"):
            raise fail(
                "universal branching ('&' between states): a game has one successor per move",
                m.start(),
            )
        elif kind == "int":
            if section == "header":
                if expect == "States:" and claim is None:
                    claim = (_number(token), m.start())
                elif expect == "AP:" and ap_claim is None:
                    ap_claim = (_number(token), m.start())
                elif expect == "Start:":
                    numbers.append((_number(token), m.start()))
            else:
                numbers.append((_number(token), m.start()))
        elif kind == "str":
            if len(token) < 2 or not token.endswith('"'):
                raise fail("unterminated string", m.start())
            if expect == "AP:":
                ap_names += 1
    if first:
        raise fail("not a HOA file: it is empty", 0)
    if section != "body":
        return  # no body: Spot's parser says what is missing
    cheap = max(len(text), sections)
    if claim is not None and claim[0] > sections and claim[0] > cheap:
        raise fail(
            f"the header claims {claim[0]:,} states but the body has {sections:,} "
            "'State:' sections (every state of a game needs its moves)",
            claim[1],
        )
    if ap_claim is not None and ap_claim[0] > ap_names and ap_claim[0] > cheap:
        raise fail(
            f"the header claims {ap_claim[0]:,} atomic propositions but names {ap_names:,}",
            ap_claim[1],
        )
    for number, offset in numbers:
        if number >= sections and number > cheap:
            raise fail(
                f"state {number:,} does not exist: the file defines {sections:,} states "
                "(numbered from 0, each with a 'State:' section)",
                offset,
            )


def _number(token: str) -> int:
    """A state or proposition count; beyond 18 digits only "too large" matters
    (and ``int`` refuses more than 4,300 digits)."""
    return int(token) if len(token) <= 18 else 10**18


def _skip_comment(text: str, start: int) -> int:
    """The end of the (nestable) comment opened at ``start``, or -1."""
    depth, pos = 0, start
    while True:
        opening = text.find("/*", pos)
        closing = text.find("*/", pos)
        if closing < 0:
            return -1
        if 0 <= opening < closing:
            depth += 1
            pos = opening + 2
        else:
            depth -= 1
            pos = closing + 2
            if depth == 0:
                return pos


def _names(aut: Any, n: int) -> tuple[str, ...] | None:
    names = aut.get_state_names() if hasattr(aut, "get_state_names") else None
    if not names:
        return None
    return tuple(str(x) for x in names)


def _edge_priorities(
    aut: Any, players: list[bool], spot: Any
) -> tuple[list[tuple[int, int, int]], list[bool]]:
    acc = aut.acc()
    code = str(acc.get_acceptance())
    if code == "t" or code == "f":
        pri = 0 if code == "t" else 1
        return [(e.src, e.dst, pri) for e in aut.edges()], players
    if acc.is_buchi():
        return [(e.src, e.dst, 2 if e.acc.has(0) else 1) for e in aut.edges()], players
    if acc.is_co_buchi():
        return [(e.src, e.dst, 1 if e.acc.has(0) else 0) for e in aut.edges()], players
    is_parity, _, _ = acc.is_parity(True)
    if not is_parity:
        original = players
        aut = spot.acd_transform(aut)
        orig = aut.get_original_states()
        players = [original[o] for o in orig]
        is_parity, _, _ = aut.acc().is_parity(True)
        if not is_parity:
            raise GameFormatError(
                "cannot convert the acceptance condition to parity", SourcePos("<hoa>", 1, 1)
            )
    aut = spot.change_parity(aut, spot.parity_kind_max, spot.parity_style_even)
    aut = spot.colorize_parity(aut, True)
    out = []
    for e in aut.edges():
        marks = list(e.acc.sets())
        out.append((e.src, e.dst, int(marks[0]) if marks else 0))
    return out, players


def _parse_error(path: str, message: str) -> GameFormatError:
    first = message.strip().splitlines()[0] if message.strip() else "cannot parse"
    m = _POS.search(first)
    if m:
        return GameFormatError(
            f"HOA: {m.group(3)}", SourcePos(path, int(m.group(1)), int(m.group(2)))
        )
    return GameFormatError(f"HOA: {first}", SourcePos(path, 1, 1))
