"""The pipeline: the one place that composes the stages.

parse → ground → automaton → product → solve → export, each stage computed
on demand, once, in its own timed block (:class:`Compilation`).  Both
objectives (the robot's, and the simulated human's with roles swapped) can
be built from one parse and one grounding: the domain graph does not depend
on whose formula is compiled, only the automaton, the product and the
solution do.  The CLI only parses arguments and calls this module;
:func:`hrli.compile`, :func:`compile_text` and :func:`compile_up` are its
library entry points.  docs/architecture.md shows the stages and the import
rule; docs/format.md the document the export writes.

Every input file is read once (:func:`read_inputs`), and the parsers work on
those texts, so a file that changes during a compilation cannot be seen in
two versions.
"""

from __future__ import annotations

import math
import os
import re
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, overload

import numpy as np

from hrli import progress as progress_display
from hrli.errors import HrliError, SourceError, SourcePos

if TYPE_CHECKING:
    from hrli.compiler.automaton import ParityAutomaton, PendingTranslation, Translator
    from hrli.compiler.model import Domain, Problem, Task
    from hrli.compiler.product import Product
    from hrli.compiler.state_graph import StateGraph
    from hrli.runtime.controller import Controller
    from hrli.runtime.templates import Templates
    from hrli.solver.game import ParityGame, TemplatePair
    from hrli.symbolic_result import SymbolicCompileResult

OBJECTIVES = ("robot", "human")
STAGES = ("parse", "ground", "automaton", "product", "solve")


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


# ------------------------------------------------------------------ inputs
@dataclass(frozen=True)
class CompileOptions:
    """Every option of a compilation (the CLI's flags, docs/cli.md).

    ``dead_end``: what a player with no applicable action does (``wait``,
    ``lose``, ``error``); ``max_states``: the exploration limit;
    ``ltl_timeout``: seconds for Spot's translation; ``progress``: a progress
    line while exploring (None: when stderr is a terminal); ``strict``: PDDL
    sloppiness (docs/pddl.md) is an error instead of a warning;
    ``on_warning`` receives the warnings (default: Python's :mod:`warnings`);
    ``backend``: ``"explicit"`` (a :class:`CompileResult`), ``"symbolic"``
    (BDDs, a :class:`hrli.symbolic_result.SymbolicCompileResult`;
    ``variable_order`` is its BDD order heuristic) or ``"auto"`` (symbolic
    when the explicit engine's memory estimate exceeds the memory available;
    docs/symbolic.md); ``max_ground`` bounds the ground actions; ``max_memory``
    (GiB, default the memory available now) is what the explicit stages'
    estimates (:mod:`hrli.compiler.budget`) are checked against before each
    starts.
    """

    dead_end: str = "wait"
    max_states: int = 5_000_000
    ltl_timeout: float = 60.0
    progress: bool | None = None
    strict: bool = False
    on_warning: Callable[[Any], None] | None = None
    backend: str = "explicit"
    variable_order: str = "object"
    max_ground: int | None = None
    max_memory: float | None = None

    def __post_init__(self) -> None:
        from hrli.symbolic_result import check_backend

        check_backend(self.backend)
        if self.dead_end not in ("wait", "lose", "error"):
            raise HrliError(f"dead_end must be 'wait', 'lose' or 'error', not {self.dead_end!r}")
        if self.max_states < 1:
            raise HrliError(f"max_states must be positive, not {self.max_states}")
        if not (isinstance(self.ltl_timeout, (int, float)) and math.isfinite(self.ltl_timeout)
                and self.ltl_timeout > 0):
            raise HrliError(
                f"ltl_timeout must be a positive number of seconds, not {self.ltl_timeout}"
            )


@dataclass(frozen=True)
class Inputs:
    """The texts of one compilation, read once: PDDL texts by name, the task's text.

    ``source`` is the document's ``source`` object (docs/format.md).
    """

    pddl: tuple[tuple[str, str], ...]
    task: tuple[str, str] | None
    source: Mapping[str, Any]


def _read(path: str) -> str:
    from hrli.textfile import read_source

    return read_source(path, "input file")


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


def read_inputs(paths: Sequence[str | os.PathLike[str]]) -> Inputs:
    """Read the input files once and tell PDDL from the task by content.

    A PDDL file starts with ``(`` (after comments), or, if damaged, still
    holds ``(define``, ``(domain``, ``(problem`` or ``(:keyword`` outside
    comments; anything else is the task file.  Files are decoded as their
    readers decode them (:func:`hrli.textfile.read_source`), so a domain with
    a byte-order mark is still PDDL, and a UTF-16, empty or binary file is
    refused by name instead of being taken for the task.
    """
    names = [os.fspath(p) for p in paths]
    pddl: list[tuple[str, str]] = []
    task: tuple[str, str] | None = None
    for name in dict.fromkeys(names):
        text = _read(name)
        content = _COMMENTS.sub("", text)
        if not content.strip():
            raise SourceError("the file holds nothing but comments", SourcePos(name, 1, 1))
        if _first_token(text) == "(" or _DEFINE.search(content):
            pddl.append((name, text))
        elif task is None:
            task = (name, text)
        else:
            raise SourceError(
                f"two task files given: {task[0]} and this one",
                SourcePos(name, 1, 1),
                hint="a PDDL domain or problem starts with '(define'; if one of the two is "
                "PDDL, its beginning is damaged",
            )
    if not pddl:
        raise HrliError(
            "no PDDL file given (expected a domain and a problem, or one file with both)"
        )
    if len(pddl) > 2:
        raise SourceError(
            f"too many PDDL files: {', '.join(n for n, _ in pddl[:2])} and this one",
            SourcePos(pddl[2][0], 1, 1),
            hint="give a domain and a problem (or one file with both) and the task file; "
            "a task file does not start with '('",
        )
    source = {"kind": "pddl", "files": names, "task": task[0] if task else None}
    return Inputs(tuple(pddl), task, source)


def split_inputs(paths: Sequence[str]) -> tuple[list[str], str | None]:
    """The PDDL paths and the task path among ``paths`` (by content, see :func:`read_inputs`)."""
    inputs = read_inputs(paths)
    return [n for n, _ in inputs.pddl], inputs.task[0] if inputs.task else None


def text_inputs(
    domain: str,
    problem: str | None,
    task: str,
    *,
    names: Sequence[str] = ("<domain>", "<problem>", "<task>"),
) -> Inputs:
    """Inputs given as strings; ``names`` name them in messages and in ``source``.

    ``problem`` None: ``domain`` holds both ``define`` forms.
    """
    if len(names) != 3:
        raise HrliError("names must name the domain, the problem and the task")
    for what, text in (("domain", domain), ("problem", problem), ("task", task)):
        if text is not None and not isinstance(text, str):
            raise HrliError(f"the {what} must be a string, not {type(text).__name__}")
    d_name, p_name, t_name = (str(n) for n in names)
    pddl = ((d_name, domain),) if problem is None else ((d_name, domain), (p_name, problem))
    files = [n for n, _ in pddl] + [t_name]
    return Inputs(pddl, (t_name, task), {"kind": "pddl", "files": files, "task": t_name})


# ------------------------------------------------------------------ the stages
@dataclass(frozen=True)
class Parsed:
    """The front end's output: the checked PDDL model and task."""

    domain: Domain
    problem: Problem
    task: Task | None


class Compilation:
    """One run of the pipeline over one set of inputs.

    Each stage is a method that computes its artefact once and caches it,
    timed under its stage name; :meth:`result` runs what is still missing.
    ``objectives`` are the formulas that will be wanted: Spot's child
    processes start now, so that their start-up overlaps parsing.  Call
    :meth:`close` (or use ``with``) to stop translators that were not used.
    """

    def __init__(
        self,
        inputs: Inputs,
        options: CompileOptions | None = None,
        *,
        objectives: Sequence[str] = ("robot",),
    ) -> None:
        for objective in objectives:
            _check_objective(objective)
        self.inputs = inputs
        self.options = options or CompileOptions()
        self.objectives = tuple(dict.fromkeys(objectives))
        show = self.options.progress
        self.timers = {o: Timer(show) for o in OBJECTIVES}
        self._shared = Timer(show)  # parse and ground: counted in both objectives' timings
        self._backend: str | None = None  # "auto" resolved (ground stage)
        self._memory: int | None = None
        self._symbolic_domain: Any = None
        self._parsed: Parsed | None = None
        self._names: tuple[str, ...] = ()
        self._propositions: list[tuple[str, Any]] | None = None
        self._graph: StateGraph | None = None
        self._translators: dict[str, Translator] = {}
        self._pending: dict[str, PendingTranslation] = {}
        self._automata: dict[str, ParityAutomaton] = {}
        self._products: dict[str, tuple[Product, ParityGame]] = {}
        self._solutions: dict[str, TemplatePair] = {}
        if inputs.task is not None and self.objectives:
            from hrli.compiler.automaton import Translator

            for objective in self.objectives:
                self._translators[objective] = Translator()

    def __enter__(self) -> Compilation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop every Spot process whose result was not collected (errors, Ctrl-C, SIGTERM)."""
        for translator in self._translators.values():
            translator.close()

    # ---------------------------------------------------------------- parse
    def parse(self) -> Parsed:
        """Stage ``parse``: the PDDL domain and problem, checked; the task, checked against them."""
        if self._parsed is not None:
            return self._parsed
        from hrli.compiler.pddl import load_pddl_texts

        with self._shared.stage("parse"):
            opts = self.options
            domain, problem = load_pddl_texts(
                self.inputs.pddl, strict=opts.strict, on_warning=opts.on_warning
            )
            task = None
            if self.inputs.task is not None:
                from hrli.compiler.task import load_task_text
                from hrli.compiler.task_query import expand, propositions

                name, text = self.inputs.task
                task = load_task_text(text, name, domain, problem)
                # The propositions, with their definitions expanded, once for
                # the labels (ground) and the automaton's names.
                self._propositions = [(n, expand(atom, task)) for n, atom in propositions(task)]
                self._names = tuple(n for n, _ in self._propositions)
        self._parsed = Parsed(domain, problem, task)
        if task is not None:
            for objective in list(self._translators):
                if _formula(task, objective) is not None:
                    self._submit(objective)
                else:  # no formula for this objective: its Spot process is not needed
                    self._translators[objective].close()
        return self._parsed

    @property
    def propositions(self) -> tuple[str, ...]:
        """The task's propositions AP (canonical names, robot formula first), after parsing."""
        self.parse()
        return self._names

    @property
    def seconds(self) -> dict[str, float]:
        """Seconds per stage so far: parse and ground, then each objective's stages."""
        out = dict(self._shared.seconds)
        for objective in OBJECTIVES:
            for stage, sec in self.timers[objective].seconds.items():
                out[stage] = out.get(stage, 0.0) + sec
        return out

    def has_objective(self, objective: str) -> bool:
        """Does the task have a formula for ``objective`` (``robot:``/``human:`` line)?"""
        task = self.parse().task
        return task is not None and _formula(task, objective) is not None

    def _submit(self, objective: str) -> None:
        if objective in self._pending or objective in self._automata:
            return
        task = self._task()
        formula = _formula(task, objective)
        if formula is None:
            assert self.inputs.task is not None
            raise HrliError(f"{self.inputs.task[0]}: the task has no '{objective}:' formula")
        translator = self._translators.get(objective)
        if translator is None or translator.used:
            from hrli.compiler.automaton import Translator

            translator = self._translators[objective] = Translator()
        with self.timers[objective].stage("automaton"):
            self._pending[objective] = translator.submit(
                formula, self._names, self.options.ltl_timeout
            )

    def _task(self) -> Task:
        task = self.parse().task
        if task is None:
            raise HrliError("no task file given (a task.ltl with 'players' and 'robot:' lines)")
        return task

    def memory(self) -> int:
        """Bytes the explicit stages may use (``max_memory``, else what is available now)."""
        if self._memory is None:
            self._memory = memory_limit(self.options.max_memory)
        return self._memory

    # ---------------------------------------------------------------- ground
    def ground(self) -> StateGraph:
        """Stage ``ground``: the reachable two-player state graph (classical without a task)."""
        if self._graph is not None:
            return self._graph
        parsed = self.parse()
        opts = self.options
        with self._shared.stage("ground", display=False):  # exploration draws its own counter
            if parsed.task is None:
                from hrli.compiler.ground import explore_classical

                graph = explore_classical(
                    parsed.domain, parsed.problem, max_states=opts.max_states,
                    max_ground=opts.max_ground, progress=opts.progress,
                )
            else:
                from hrli.compiler.ground import build_state_graph

                graph = _ground_within(
                    build_state_graph, self.memory(), parsed.domain, parsed.problem,
                    parsed.task, dead_end=opts.dead_end, max_states=opts.max_states,
                    progress=opts.progress, max_ground=opts.max_ground,
                    propositions=self._propositions,
                )
        self._graph = graph
        return graph

    # ---------------------------------------------------------------- automaton
    def automaton(self, objective: str = "robot") -> ParityAutomaton:
        """Stage ``automaton``: Spot's deterministic parity automaton of the objective's formula."""
        _check_objective(objective)
        if objective not in self._automata:
            self._submit(objective)
            with self.timers[objective].stage("automaton"):
                self._automata[objective] = self._pending.pop(objective).result()
        return self._automata[objective]

    # ---------------------------------------------------------------- product
    def product(self, objective: str = "robot") -> tuple[Product, ParityGame]:
        """Stage ``product``: the product game, in the solver's convention.

        The solver's player 0 holds the objective, so for the human's
        objective the owners are flipped (docs/format.md maps them back).
        """
        if objective not in self._products:
            graph = self.ground()
            automaton = self.automaton(objective)
            from hrli.compiler import budget
            from hrli.compiler.product import build_product

            budget.check("product" if automaton.n_states == 1 else "product-copy",
                         graph.n_states, graph.n_edges, self.memory())
            with self.timers[objective].stage("product"):
                product = build_product(graph, automaton, graph.lose)
                game = product.game
                if objective == "human":
                    from hrli.solver.game import ParityGame

                    game = ParityGame((1 - game.owner).astype(np.int8), game.priority,
                                      game.offsets, game.targets, game.initial)
            self._products[objective] = (product, game)
        return self._products[objective]

    # ---------------------------------------------------------------- solve
    def solve(self, objective: str = "robot") -> TemplatePair:
        """Stage ``solve``: the cooperative and zero-sum regions and the template pair (Prop. 2)."""
        if objective not in self._solutions:
            _, game = self.product(objective)
            from hrli.compiler import budget
            from hrli.solver.templates import synthesize

            budget.check("solve", game.n, game.m, self.memory())
            with self.timers[objective].stage("solve"):
                self._solutions[objective] = synthesize(game)
        return self._solutions[objective]

    # ---------------------------------------------------------------- result
    def backend(self) -> str:
        """The backend that runs: the option's, with ``"auto"`` decided by a symbolic count."""
        if self._backend is None:
            backend = self.options.backend
            if backend == "auto":
                parsed = self.parse()
                with self._shared.stage("ground"):
                    fits, self._symbolic_domain = explicit_fits(
                        parsed.domain, parsed.problem, self._task(), self.options.dead_end
                    )
                backend = "explicit" if fits else "symbolic"
            self._backend = backend
        return self._backend

    def result(self, objective: str = "robot") -> CompileResult:
        """Every stage up to the templates for ``objective``, as a :class:`CompileResult`."""
        if self.backend() != "explicit":
            raise HrliError("this compilation runs the symbolic backend: use symbolic_result()")
        pair = self.solve(objective)
        parsed = self.parse()
        product, game = self.product(objective)
        assert parsed.task is not None  # solve needed a task
        timings = {**self._shared.seconds, **self.timers[objective].seconds}
        return CompileResult(
            domain=parsed.domain,
            problem=parsed.problem,
            task=parsed.task,
            graph=self.ground(),
            automaton=self.automaton(objective),
            product=product,
            game=game,
            templates=pair,
            objective=objective,
            source=dict(self.inputs.source),
            timings=timings,
        )

    def symbolic_result(self, objective: str = "robot") -> SymbolicCompileResult:
        """The symbolic stages after parsing (docs/symbolic.md), for ``objective``."""
        parsed = self.parse()
        task = self._task()
        automaton = self.automaton(objective)
        timer = Timer(self.options.progress)
        timer.seconds.update(self._shared.seconds)
        timer.seconds.update(self.timers[objective].seconds)
        result = compile_symbolic(
            parsed.domain, parsed.problem, task, automaton, objective=objective,
            dead_end=self.options.dead_end, source=dict(self.inputs.source), timer=timer,
            order=self.options.variable_order, symbolic_domain=self._symbolic_domain,
        )
        self._symbolic_domain = result.symbolic_domain  # one symbolic domain for both
        return result

    def any_result(self, objective: str = "robot") -> CompileResult | SymbolicCompileResult:
        """:meth:`result` or :meth:`symbolic_result`, as :meth:`backend` decides."""
        if self.backend() == "explicit":
            return self.result(objective)
        return self.symbolic_result(objective)


def _check_objective(objective: str) -> None:
    if objective not in OBJECTIVES:
        raise HrliError(f"objective must be 'robot' or 'human', not {objective!r}")


def _formula(task: Task, objective: str) -> Any:
    return task.robot if objective == "robot" else task.human


# ------------------------------------------------------------------ the result
@dataclass
class CompileResult:
    """Everything one compilation produced, with back-maps to PDDL.

    ``game`` is the product parity game in the solver's convention (player 0
    holds the objective), ``templates`` the template pair (Π_r, Π_h) of
    Prop. 2 over its edges, ``graph`` the domain state graph, ``product``
    the back-maps from game vertices and edges to domain states, automaton
    states and domain edges; ``timings`` the seconds per stage (``export``
    once :meth:`save` ran).  :meth:`document` is the templates file of
    docs/format.md; :meth:`load` the runtime's view of it, :meth:`controller`
    a :class:`hrli.Controller` on it.
    """

    domain: Domain
    problem: Problem
    task: Task
    graph: StateGraph
    automaton: ParityAutomaton
    product: Product
    game: ParityGame
    templates: TemplatePair
    objective: str
    source: dict[str, Any]
    timings: dict[str, float] = field(default_factory=dict)
    _loaded: Templates | None = field(default=None, repr=False, compare=False)

    @property
    def stats(self) -> dict[str, Any]:
        """Sizes of every stage's artefact (the document's ``stats``)."""
        return {
            "states": int(self.graph.n_states),
            "domain_edges": int(self.graph.n_edges),
            "fluents": len(self.graph.fluents),
            "propositions": len(self.graph.propositions),
            "automaton_states": int(self.automaton.n_states),
            "vertices": int(self.game.n),
            "edges": int(self.game.m),
            "dead_ends": int(self.graph.dead_ends),
            "cooperative_vertices": int(np.count_nonzero(self.templates.cooperative)),
            "zero_sum_vertices": int(np.count_nonzero(self.templates.robot_wins)),
        }

    @property
    def cooperative_win(self) -> bool:
        """Can the task be met from the initial vertex, with a cooperative other player?"""
        return bool(self.templates.cooperative[self.game.initial])

    @property
    def wins_alone(self) -> bool:
        """Does the objective's player win from the initial vertex against every opponent?"""
        return bool(self.templates.robot_wins[self.game.initial])

    def document(self, timings: bool = True) -> dict[str, Any]:
        """The templates document of docs/format.md (with ``timings`` unless asked not to)."""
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

    def to_json(self, timings: bool = True) -> str:
        """The document as compact, deterministic JSON text (sorted keys)."""
        from hrli.compiler.export import dumps

        return dumps(self.document(timings))

    def save(
        self,
        path: str | os.PathLike[str],
        *,
        timings: bool = True,
        binary: bool = False,
        hoa: str | os.PathLike[str] | None = None,
        pg: str | os.PathLike[str] | None = None,
    ) -> dict[str, float]:
        """Write the templates file to ``path`` (``-``: stdout), atomically.

        ``binary`` writes its binary encoding instead of JSON (docs/format.md);
        ``hoa``/``pg`` also write the game in HOA or pgsolver format.  Each
        writer is a timed stage (``export``, ``hoa``, ``pg``), added to
        :attr:`timings`; returns those seconds.
        """
        from hrli.compiler.export import dumps, game_to_hoa, write_atomic

        timer = Timer()
        with timer.stage("export"):
            if binary:
                from hrli.compiler.export import write_templates_binary

                write_templates_binary(
                    os.fspath(path),
                    self.game,
                    self.templates,
                    source=self.source,
                    objective=self.objective,
                    domain=binary_domain(self.graph, self.product),
                    automaton=self.automaton,
                    stats=self.stats,
                    timings=self.timings if timings else None,
                )
            else:
                write_atomic(os.fspath(path), dumps(self.document(timings)))
        if hoa is not None:
            with timer.stage("hoa"):
                write_atomic(os.fspath(hoa), game_to_hoa(self.game))
        if pg is not None:
            from hrli.solver.pgsolver import write_pgsolver

            with timer.stage("pg"):
                write_atomic(os.fspath(pg), write_pgsolver(self.game))
        self.timings.update(timer.seconds)
        return timer.seconds

    def load(self) -> Templates:
        """The runtime's view of the document (hrli.runtime.templates), built once."""
        if self._loaded is None:
            from hrli.runtime.templates import load_templates

            self._loaded = load_templates(self.document(timings=False))
        return self._loaded

    def controller(self, **options: Any) -> Controller:
        """A :class:`hrli.Controller` on this result (the robot's objective only).

        ``options`` are the controller's: ``alpha``, ``seed``, ``window``, ….
        """
        if self.objective != "robot":
            raise HrliError("a controller runs the robot's templates: compile objective 'robot'")
        from hrli.runtime.controller import Controller

        return Controller(self.load(), **options)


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


# ------------------------------------------------------------------ entry points
def _options(options: Mapping[str, Any]) -> CompileOptions:
    try:
        return CompileOptions(**options)
    except TypeError as exc:  # an unknown keyword: name it, with the known ones
        known = ", ".join(CompileOptions.__dataclass_fields__)
        raise HrliError(f"{exc.args[0]}; the options are: {known}") from None


@overload
def compile_inputs(
    inputs: Inputs, *, objective: str = ..., backend: Literal["explicit"] = ..., **options: Any
) -> CompileResult: ...
@overload
def compile_inputs(
    inputs: Inputs, *, objective: str = ..., backend: str, **options: Any
) -> CompileResult | SymbolicCompileResult: ...
def compile_inputs(
    inputs: Inputs, *, objective: str = "robot", backend: str = "explicit", **options: Any
) -> CompileResult | SymbolicCompileResult:
    """Compile read or given inputs for one objective (see :class:`CompileOptions`)."""
    _check_objective(objective)
    opts = _options({**options, "backend": backend})
    with Compilation(inputs, opts, objectives=(objective,)) as run:
        run._task()  # a missing task file is reported before grounding
        return run.any_result(objective)


@overload
def compile_files(
    *paths: str | os.PathLike[str], objective: str = ..., backend: Literal["explicit"] = ...,
    **options: Any,
) -> CompileResult: ...
@overload
def compile_files(
    *paths: str | os.PathLike[str], objective: str = ..., backend: str, **options: Any
) -> CompileResult | SymbolicCompileResult: ...
def compile_files(
    *paths: str | os.PathLike[str], objective: str = "robot", backend: str = "explicit",
    **options: Any,
) -> CompileResult | SymbolicCompileResult:
    """Compile PDDL + task files into the template pair.

    ``paths`` are the domain and problem files (or one file with both) and
    the task file, in any order.  ``objective="human"`` compiles the human's
    formula with roles swapped (the simulated human's own templates).
    ``options`` are those of :class:`CompileOptions` (``dead_end``,
    ``max_states``, ``ltl_timeout``, ``progress``, ``strict``, ``on_warning``,
    ``variable_order``); ``backend="symbolic"`` or ``"auto"`` may give a
    :class:`hrli.symbolic_result.SymbolicCompileResult`.
    """
    return compile_inputs(read_inputs(paths), objective=objective, backend=backend, **options)


def compile_pair(
    inputs: Inputs | Sequence[str | os.PathLike[str]],
    options: CompileOptions | None = None,
    **keywords: Any,
) -> tuple[CompileResult, CompileResult | None]:
    """The robot's and the human's results from one parse and one grounding.

    The human's is None when the task has no ``human:`` formula.  This is
    what ``hrli simulate``, ``hrli play`` and ``hrli experiment`` compile.
    ``options`` (or the same as keywords) are :class:`CompileOptions`.
    """
    if not isinstance(inputs, Inputs):
        inputs = read_inputs(inputs)
    if options is None:
        options = _options(keywords)
    elif keywords:
        raise HrliError("give the options either as CompileOptions or as keywords, not both")
    if options.backend != "explicit":
        raise HrliError("the runtime's two files are compiled by the explicit backend")
    with Compilation(inputs, options, objectives=OBJECTIVES) as run:
        robot = run.result("robot")
        human = run.result("human") if run.has_objective("human") else None
    return robot, human


def save_pair(
    inputs: Inputs | Sequence[str | os.PathLike[str]],
    robot_path: str | os.PathLike[str],
    human_path: str | os.PathLike[str],
    options: CompileOptions | None = None,
) -> tuple[str, str]:
    """Compile both objectives from one grounding and write their templates files.

    Without timings, so one game always gives the same bytes.  The task
    must have a ``human:`` formula (a simulated human needs its own task).
    """
    if not isinstance(inputs, Inputs):
        inputs = read_inputs(inputs)
    robot, human = compile_pair(inputs, options)
    if human is None:
        task = inputs.task[0] if inputs.task else "the task"
        raise HrliError(f"{task}: the task has no 'human:' formula (the simulated human's task)")
    robot.save(robot_path, timings=False)
    human.save(human_path, timings=False)
    return os.fspath(robot_path), os.fspath(human_path)


def compile_text(
    domain: str,
    problem: str | None,
    task: str,
    *,
    objective: str = "robot",
    names: Sequence[str] = ("<domain>", "<problem>", "<task>"),
    **options: Any,
) -> CompileResult:
    """:func:`compile_files` on strings.

    Errors name ``<domain>``, ``<problem>`` and ``<task>`` (or ``names``)
    with line and column.  ``problem`` None: ``domain`` holds both
    ``define`` forms.  With ``names`` equal to the file paths the document
    is the one :func:`compile_files` writes for those files.
    """
    return compile_inputs(text_inputs(domain, problem, task, names=names),
                          objective=objective, **options)


def compile_up(
    problem: Any,
    task: str,
    *,
    objective: str = "robot",
    names: Sequence[str] = ("<domain>", "<problem>", "<task>"),
    **options: Any,
) -> CompileResult:
    """Compile a unified-planning ``Problem`` with a task given as text.

    The problem goes through unified-planning's own PDDL writer
    (``unified_planning.io.PDDLWriter``) and then through :func:`compile_text`,
    so the task names actions, predicates and objects as that writer spells
    them (it renames only identifiers that are not valid PDDL).  Requirements
    the writer leaves out are inferred with a warning (docs/pddl.md).  Needs
    the ``up`` extra: ``pip install 'hrli[up]'``.
    """
    try:
        from unified_planning.io import PDDLWriter
    except ImportError:
        raise HrliError(
            "compile_up needs unified-planning: pip install 'hrli[up]'"
        ) from None
    try:
        writer = PDDLWriter(problem)
        domain_text, problem_text = writer.get_domain(), writer.get_problem()
    except Exception as exc:  # unified-planning's own errors: name the problem, not a bug here
        raise HrliError(
            f"unified-planning cannot write this problem as PDDL: {type(exc).__name__}: {exc}"
        ) from None
    return compile_text(domain_text, problem_text, task, objective=objective, names=names,
                        **options)


# ------------------------------------------------------------------ the memory budget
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


# ------------------------------------------------------------------ the symbolic backend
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
