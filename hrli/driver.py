"""The pipeline, as one function that reads like it (docs/architecture.md §8).

parse → ground → automaton → product → solve → export, each stage in a timed
block.  The CLI only parses arguments and calls :func:`compile_files`; the
library entry point :func:`hrli.compile` is the same function.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hrli import progress as progress_display
from hrli.errors import HrliError, SourceError, SourcePos


class Timer:
    """Wall-clock seconds per named stage, in the order the stages ran."""

    def __init__(self, show: bool | None = None) -> None:
        self.seconds: dict[str, float] = {}
        self.show = show

    @contextmanager
    def stage(self, name: str, *, display: bool = True) -> Iterator[None]:
        """Time the block; show its name on stderr while it runs (hrli.progress).

        ``display=False`` for a stage that draws its own progress (grounding).
        """
        start = time.perf_counter()
        try:
            if display:
                with progress_display.stage(name, show=self.show):
                    yield
            else:
                yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - start


@dataclass
class CompileResult:
    """Everything one compilation produced, with back-maps to PDDL.

    ``game`` is the product parity game in the solver's convention (player 0
    holds the objective), ``templates`` the :class:`~hrli.solver.game.TemplatePair`,
    ``graph`` the domain :class:`StateGraph`, ``product`` the back-maps.
    """

    domain: Any
    problem: Any
    task: Any
    graph: Any
    automaton: Any
    product: Any
    game: Any
    templates: Any
    objective: str
    source: dict[str, Any]
    timings: dict[str, float] = field(default_factory=dict)
    _doc: dict[str, Any] | None = None

    @property
    def stats(self) -> dict[str, Any]:
        """Sizes of every stage and the seconds each took, as ``--stats`` prints them."""
        return {
            "states": int(self.graph.n_states),
            "domain_edges": int(self.graph.n_edges),
            "fluents": len(self.graph.fluents),
            "propositions": len(self.graph.propositions),
            "automaton_states": int(self.automaton.n_states),
            "vertices": int(self.game.n),
            "edges": int(self.game.m),
            "dead_ends": int(getattr(self.graph, "dead_ends", 0)),
            "cooperative_vertices": int(np.count_nonzero(self.templates.cooperative)),
            "zero_sum_vertices": int(np.count_nonzero(self.templates.robot_wins)),
        }

    def document(self, timings: bool = True) -> dict[str, Any]:
        """The templates document of docs/format.md, as a dict (``timings=False`` leaves the stage
        times out).
        """
        from hrli.compiler.export import templates_document

        return templates_document(
            self.game,
            self.templates,
            source=self.source,
            objective=self.objective,
            domain=_domain_view(self),
            automaton=self.automaton,
            stats=self.stats,
            timings=self.timings if timings else None,
        )

    def write(self, path: str, *, binary: bool, timings: bool = True) -> None:
        """Write the templates file: JSON (docs/format.md) or its binary encoding."""
        if not binary:
            from hrli.compiler.export import dumps, write_atomic

            write_atomic(path, dumps(self.document(timings)))
            return
        from hrli.compiler.export import write_templates_binary

        write_templates_binary(
            path,
            self.game,
            self.templates,
            source=self.source,
            objective=self.objective,
            domain=binary_domain(self.graph, self.product),
            automaton=self.automaton,
            stats=self.stats,
            timings=self.timings if timings else None,
        )

    def to_json(self, timings: bool = True) -> str:
        """The templates file as text: sorted keys, deterministic (``timings=False`` for
        byte-identical output).
        """
        from hrli.compiler.export import dumps

        return dumps(self.document(timings))


def _domain_view(result: CompileResult) -> Any:
    from hrli.compiler.export import DomainView

    graph, product = result.graph, result.product
    props = graph.propositions
    weights = (1 << np.arange(len(props), dtype=np.int64)) if props else np.zeros(0, np.int64)
    label = (
        (np.asarray(graph.labels, dtype=np.int64) * weights).sum(axis=1)
        if props
        else (np.zeros(graph.n_states, dtype=np.int64))
    )
    actions = np.array(graph.actions, dtype=object)
    edge_action = actions[np.asarray(graph.edge_action)[product.domain_edge]].tolist()
    return DomainView(
        propositions=tuple(props),
        state_atoms=state_atoms(graph),
        state_owner=np.asarray(graph.owner),
        state_label=label,
        vertex_state=product.state,
        vertex_automaton_state=product.automaton_state,
        edge_action=edge_action,
    )


def binary_domain(graph: Any, product: Any) -> Any:
    """The domain side of the binary encoding, as arrays (see ``BinaryDomain``)."""
    from hrli.compiler.export import BinaryDomain

    n = graph.n_states
    names = list(graph.fluents) + list(graph.derived)
    order = np.argsort(np.array(names, dtype=object), kind="stable")
    n_fluents = len(graph.fluents)
    bits = np.ascontiguousarray(graph.bits, dtype="<u8").view(np.uint8).reshape(n, -1)
    width = (len(names) + 7) // 8
    if not graph.derived and bool(np.all(order == np.arange(len(names)))):
        # Fluents already in name order: the bitset rows are the packed matrix.
        packed = bits[:, :width]
    else:
        packed = np.zeros((n, width), dtype=np.uint8)
        step = 1 << 18
        for lo in range(0, n, step):
            rows = np.unpackbits(bits[lo : lo + step], axis=1, bitorder="little")
            matrix = rows[:, :n_fluents].astype(bool)
            if graph.derived:
                matrix = np.concatenate(
                    [matrix, graph.derived_values(graph.bits[lo : lo + step])], axis=1
                )
            packed[lo : lo + step] = np.packbits(matrix[:, order], axis=1, bitorder="little")
    labels = np.packbits(np.asarray(graph.labels, dtype=bool), axis=1, bitorder="little")
    label = np.zeros(n, dtype=np.uint64)
    for byte in range(labels.shape[1]):
        label |= labels[:, byte].astype(np.uint64) << np.uint64(8 * byte)
    edge_action = np.asarray(graph.edge_action)
    if not product.identity:
        edge_action = edge_action[product.domain_edge]
    return BinaryDomain(
        propositions=tuple(graph.propositions),
        atoms=tuple(np.array(names, dtype=object)[order].tolist()),
        state_atoms=packed,
        state_owner=np.asarray(graph.owner),
        state_label=label,
        vertex_state=None if product.identity else product.state,
        vertex_automaton_state=None if product.identity else product.automaton_state,
        actions=tuple(graph.actions),
        edge_action=edge_action,
    )


def state_atoms(graph: Any) -> list[list[str]]:
    """The sorted true atoms of every state, decoded from the bitsets at once.

    ``graph.atoms(s)`` does the same for one state; for tens of thousands of
    states a per-state Python loop over fluents dominates the export, so the
    bit matrix is unpacked with numpy and split by row.
    """
    n = graph.n_states
    bits = np.ascontiguousarray(graph.bits, dtype="<u8")
    matrix = np.unpackbits(bits.view(np.uint8).reshape(n, -1), axis=1, bitorder="little")
    matrix = matrix[:, : len(graph.fluents)].astype(bool)
    names = list(graph.fluents)
    if graph.derived:
        matrix = np.concatenate([matrix, graph.derived_values()], axis=1)
        names += list(graph.derived)
    order = np.argsort(np.array(names, dtype=object), kind="stable")
    matrix = matrix[:, order]
    ordered = np.array(names, dtype=object)[order]
    rows, cols = np.nonzero(matrix)
    bounds = np.searchsorted(rows, np.arange(n + 1)).tolist()
    flat = ordered[cols].tolist()
    return [flat[bounds[s] : bounds[s + 1]] for s in range(n)]


def split_inputs(paths: tuple[str, ...]) -> tuple[list[str], str | None]:
    """Tell PDDL files from the task file by content.

    A PDDL file starts with ``(`` (after comments), or, if damaged, still
    holds ``(define``, ``(domain``, ``(problem`` or ``(:keyword`` outside
    comments; anything else is the task file.  Files are decoded as
    their readers will decode them (:func:`hrli.textfile.read_source`), so a
    domain with a byte-order mark is still PDDL, and a UTF-16, empty or
    binary file is refused by name instead of being taken for the task.
    """
    from hrli.textfile import read_source

    pddl: list[str] = []
    task: str | None = None
    for p in paths:
        text = read_source(p, "input file")
        content = _COMMENTS.sub("", text)
        if not content.strip():
            raise SourceError("the file holds nothing but comments", SourcePos(p, 1, 1))
        if _first_token(text) == "(" or _DEFINE.search(content):
            pddl.append(p)
        elif task is None:
            task = p
        else:
            raise SourceError(
                f"two task files given: {task} and this one",
                SourcePos(p, 1, 1),
                hint="a PDDL domain or problem starts with '(define'; if one of the two is "
                "PDDL, its beginning is damaged",
            )
    if not pddl:
        raise HrliError(
            "no PDDL file given (expected a domain and a problem, or one file with both)"
        )
    if len(pddl) > 2:
        raise SourceError(
            f"too many PDDL files: {', '.join(pddl[:2])} and this one",
            SourcePos(pddl[2], 1, 1),
            hint="give a domain and a problem (or one file with both) and the task file; "
            "a task file does not start with '('",
        )
    return pddl, task


# Forms only PDDL has: a task formula never opens a parenthesis with a
# PDDL keyword.
_COMMENTS = re.compile(r"[;#][^\n]*")  # PDDL's and the task language's
_DEFINE = re.compile(r"\(\s*(?:define|domain|problem)\b|\(\s*:[a-z]", re.IGNORECASE)


def _first_token(text: str) -> str:
    for line in text.splitlines():
        stripped = line.split(";", 1)[0].strip()
        if stripped:
            return stripped[0]
    return ""


def compile_files(
    *paths: str,
    objective: str = "robot",
    dead_end: str = "wait",
    max_states: int = 5_000_000,
    max_ground: int | None = None,
    ltl_timeout: float = 60.0,
    progress: bool | None = None,
    on_warning: Callable[[Any], None] | None = None,
    backend: str = "explicit",
    variable_order: str = "object",
    max_memory: float | None = None,
) -> Any:
    """Compile PDDL + task files into the template pair.

    ``paths`` are the domain and problem files (or one file with both) and
    the task file, in any order.  ``objective="human"`` compiles the human's
    formula with roles swapped (the simulated human's own templates).
    ``on_warning`` receives PDDL warnings (sloppy but readable input); by
    default they go through Python's :mod:`warnings`.  ``backend`` is
    ``"explicit"`` (a :class:`CompileResult`), ``"symbolic"`` (BDDs, a
    :class:`hrli.symbolic_result.SymbolicCompileResult`; ``variable_order``
    is its BDD order heuristic) or ``"auto"`` (symbolic when the explicit
    engine's memory estimate exceeds the memory available; docs/symbolic.md).
    ``max_memory`` (GiB, default the memory available now) is what the
    explicit stages' estimates (:mod:`hrli.compiler.budget`) are checked
    against before each starts.
    """
    from hrli.compiler.automaton import Translator, check_timeout
    from hrli.compiler.ground import build_state_graph
    from hrli.compiler.pddl import load_pddl
    from hrli.compiler.product import build_product
    from hrli.compiler.task import load_task, propositions
    from hrli.solver.templates import synthesize

    if objective not in ("robot", "human"):
        raise HrliError("objective must be 'robot' or 'human'")
    pddl_paths, task_path = split_inputs(paths)
    if task_path is None:
        raise HrliError("no task file given (a task.ltl with 'players' and 'robot:' lines)")
    from hrli.symbolic_result import check_backend

    check_backend(backend)
    timer = Timer(progress)
    check_timeout(ltl_timeout)
    # Spot starts in its own process now, so its start-up overlaps parsing;
    # leaving the block kills it on every path (errors, Ctrl-C, SIGTERM).
    with Translator() as translator:
        with timer.stage("parse"):
            domain, problem = load_pddl(*pddl_paths, on_warning=on_warning)
            task = load_task(task_path, domain, problem)
        formula = task.robot if objective == "robot" else task.human
        if formula is None:
            raise HrliError(f"{task_path}: the task has no '{objective}:' formula")
        names = tuple(name for name, _ in propositions(task))
        with timer.stage("automaton"):
            pending = translator.submit(formula, names, ltl_timeout)
        source = {"kind": "pddl", "files": list(paths), "task": task_path}
        symbolic_domain = None
        if backend == "auto":
            with timer.stage("ground"):
                fits, symbolic_domain = explicit_fits(domain, problem, task, dead_end)
            backend = "explicit" if fits else "symbolic"
        if backend == "symbolic":
            with timer.stage("automaton"):
                automaton = pending.result()
        else:
            available = memory_limit(max_memory)
            with timer.stage("ground", display=False):
                graph = _ground_within(
                    build_state_graph, available, domain, problem, task, dead_end=dead_end,
                    max_states=max_states, progress=progress, max_ground=max_ground,
                )
            with timer.stage("automaton"):
                automaton = pending.result()
    if backend == "symbolic":
        return compile_symbolic(
            domain, problem, task, automaton, objective=objective, dead_end=dead_end,
            source=source, timer=timer, order=variable_order, symbolic_domain=symbolic_domain,
        )
    from hrli.compiler import budget

    budget.check("product" if automaton.n_states == 1 else "product-copy",
                 graph.n_states, graph.n_edges, available)
    with timer.stage("product"):
        product = build_product(graph, automaton, getattr(graph, "lose", None))
        game = product.game
        if objective == "human":
            # The solver's player 0 holds the objective: flip owners.
            from hrli.solver.game import ParityGame

            game = ParityGame(
                (1 - game.owner).astype(np.int8),
                game.priority,
                game.offsets,
                game.targets,
                game.initial,
            )
    budget.check("solve", game.n, game.m, available)
    with timer.stage("solve"):
        pair = synthesize(game)
    return CompileResult(
        domain,
        problem,
        task,
        graph,
        automaton,
        product,
        game,
        pair,
        objective,
        source,
        timer.seconds,
    )


def memory_limit(max_memory: float | None) -> int:
    """Bytes the explicit stages may use: ``max_memory`` GiB, else what is available now."""
    if max_memory is not None:
        if max_memory <= 0:
            raise HrliError("--max-memory must be a positive number of GiB")
        return int(max_memory * 2**30)
    from hrli.symbolic_result import available_memory

    return available_memory()


def _ground_within(build: Callable[..., Any], available: int, *args: Any, max_states: int,
                   **kwargs: Any) -> Any:
    """Ground with the state limit lowered to what the later stages can hold."""
    from hrli.compiler import budget
    from hrli.errors import LimitExceeded

    cap = budget.state_limit(max_states, available)
    try:
        return build(*args, max_states=cap, **kwargs)
    except LimitExceeded as exc:
        if cap >= max_states:
            raise
        raise LimitExceeded(
            f"stopped exploring at {cap:,} states: the later stages would not fit in the "
            f"{available / 2**30:.2f} GiB available (about {budget.per_state():,.0f} bytes "
            f"per state); raise --max-memory, or free memory ({exc})"
        ) from None


def compile_symbolic(
    domain: Any,
    problem: Any,
    task: Any,
    automaton: Any,
    *,
    objective: str,
    dead_end: str,
    source: dict[str, Any],
    timer: Any,
    order: str = "object",
    symbolic_domain: Any = None,
) -> Any:
    """The symbolic stages after parsing (the automaton already translated)."""
    from hrli.compiler.symbolic_ground import (
        build_symbolic_domain,
        check_dead_ends,
        reachable_states,
    )
    from hrli.compiler.symbolic_product import build_symbolic_product
    from hrli.solver.symbolic import synthesize

    with timer.stage("ground"):
        sd = symbolic_domain
        if sd is None:
            sd = build_symbolic_domain(domain, problem, task, dead_end=dead_end, order=order)
        if dead_end == "error":
            check_dead_ends(sd, reachable_states(sd))
    with timer.stage("product"):
        product = build_symbolic_product(sd, automaton, objective)
    with timer.stage("solve"):
        pair = synthesize(product.game)
    from hrli.symbolic_result import SymbolicCompileResult

    return SymbolicCompileResult(
        domain, problem, task, sd, automaton, product, pair, objective, source, timer.seconds
    )


def explicit_fits(domain: Any, problem: Any, task: Any, dead_end: str) -> tuple[bool, Any]:
    """Whether the explicit engine's estimated memory fits what is available.

    Returns the verdict and the symbolic domain built for the count (reused
    if the symbolic backend runs).
    """
    from hrli.compiler import budget
    from hrli.compiler.symbolic_ground import build_symbolic_domain, reachable_states
    from hrli.symbolic_result import available_memory

    sd = build_symbolic_domain(domain, problem, task, dead_end=dead_end)
    b = sd.bdd
    states = b.count(reachable_states(sd), b.cube(sd.variables))
    # The explicit stages' measured budget (hrli.compiler.budget), per state.
    return states * budget.per_state() <= available_memory(), sd
