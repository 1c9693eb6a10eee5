"""The adaptive robot in Overcooked-AI's own simulator (extra ``overcooked``).

:class:`OvercookedBridge` plays one interaction of :class:`hrli.Controller`
(the robot, cook 1) and a human policy (cook 2) inside Overcooked-AI's
``OvercookedGridworld``: every move of hrli's turn-based game becomes one or
more *ticks* of the simulator, a joint action of both cooks, in which the cook
who does not move stands still:

* ``move A from to`` — one tick in the direction from ``from`` to ``to``;
* ``wait A`` — one tick in which both cooks stay;
* an interaction with a station — a tick that turns the cook towards the
  station first, unless it faces it already (a motion towards a tile that is
  not floor turns without moving), then one ``interact`` tick;
* ``plate-soup`` — before the ``interact``, as many ticks of both cooks
  staying as the pot still needs to cook (the model's soup is ready at once,
  the simulator's after its cooking time).

After **every** tick the simulator's state is read back into hrli's atoms
(:func:`abstract_state`) and compared with the controller's state: after the
last tick of a move with the state the move reached, after the others with
the state before the move (nothing but orientation and cooking time may have
changed).  A difference raises :class:`StateMismatch`, which names both
states; it is never ignored.  Soups are counted from the simulator's own
delivery events and rewards; the simulator is given orders for 1-, 2- and
3-onion soups (``start_all_orders``) so that every soup the model can serve
is an order and pays.

Why ``OvercookedGridworld`` and not ``OvercookedEnv``: the environment
wrapper's ``step`` is the gridworld's ``get_state_transition`` plus episode
statistics, but it first computes a motion planner and pickles it into the
installed package's data directory, and its module does not import under
numpy 2.  The bridge steps the gridworld itself, with the same transition
function, and keeps its own statistics.  See docs/overcooked-ai.md.

The geometry comes from the model's names (docs/overcooked-ai.md, "Names"):
a floor cell ``cXY`` or ``cX_Y`` is column X, row Y; a station is its
prefix (``pot``, ``onion``, ``dish``, ``serve``, ``counter``) and the same
coordinates.  The bridge checks them against the grid before the first tick.

This module imports only the runtime (and the simulator, lazily).
"""

from __future__ import annotations

import random
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from hrli.errors import HrliError
from hrli.runtime.controller import Controller
from hrli.runtime.human import SimulatedHuman
from hrli.runtime.templates import Templates, action_words
from hrli.runtime.tracker import Tracker

ROBOT_COOK, HUMAN_COOK = 0, 1
COOK = {"robot": ROBOT_COOK, "human": HUMAN_COOK}
POT_CAPACITY = 3
#: start_all_orders for the simulator: every soup the model can serve.
ONION_ORDERS = [{"ingredients": ["onion"] * k} for k in range(1, POT_CAPACITY + 1)]
_NAME = re.compile(r"(c|pot|onion|dish|serve|counter)(?:(\d)(\d)|(\d+)_(\d+))")
_TILE = {"pot": "P", "onion": "O", "dish": "D", "serve": "S", "counter": "X"}
#: interaction schema -> the index of the station among its arguments
_INTERACTIONS = {
    "pick-onion": 3,
    "take-dish": 3,
    "put-onion": 3,
    "add-onion": 3,
    "start-cooking": 3,
    "plate-soup": 3,
    "put-down": 3,
    "pick-up": 3,
    "deliver": 3,
}
#: how long to wait for a pot before the bridge calls the simulator stuck
MAX_WAIT_TICKS = 1000


class StateMismatch(HrliError):
    """The simulator's state, read back into atoms, differs from hrli's state."""


def _simulator() -> Any:
    import contextlib
    import io

    from hrli.envs import require

    # The package registers a gym environment on import, and gym prints a notice about
    # itself to stderr; the bridge never uses gym, so the notice is noise.
    with contextlib.redirect_stderr(io.StringIO()):
        return require("overcooked_ai_py.mdp.overcooked_mdp", "overcooked",
                       "the Overcooked-AI bridge")


def place(name: str) -> tuple[str, tuple[int, int]] | None:
    """``("c", (1, 2))`` for ``c12``, ``("pot", (2, 0))`` for ``pot20``; None for other names."""
    m = _NAME.fullmatch(name)
    if m is None:
        return None
    x, y = (m.group(2), m.group(3)) if m.group(2) is not None else (m.group(4), m.group(5))
    return m.group(1), (int(x), int(y))


def _xy(name: str) -> tuple[int, int]:
    p = place(name)
    if p is None:
        raise HrliError(f"{name!r} is not an Overcooked-AI model name (cXY or a station kindXY)")
    return p[1]


def _item(obj: Any) -> str:
    """The model's item for a simulator object: onion, dish, soupK."""
    if obj.name == "soup":
        ingredients = list(obj.ingredients)
        if any(i != "onion" for i in ingredients):
            return "soup-with-" + "-".join(sorted(ingredients))
        return f"soup{len(ingredients)}"
    return str(obj.name)


@dataclass(frozen=True)
class Kitchen:
    """The modelled places: floor cells, pots and counters by name, from the initial state."""

    cells: dict[str, tuple[int, int]]
    pots: dict[str, tuple[int, int]]
    counters: dict[str, tuple[int, int]]
    agents: tuple[str, str] = ("robot", "human")

    @staticmethod
    def from_atoms(atoms: Iterable[str], grid: Sequence[str]) -> Kitchen:
        """The kitchen of a state, read from its true atoms and the layout's ``grid``."""
        cells: dict[str, tuple[int, int]] = {}
        pots: dict[str, tuple[int, int]] = {}
        counters: dict[str, tuple[int, int]] = {}
        for atom in atoms:
            w = action_words(atom).split()
            if w[0] in ("free", "at"):
                cells[w[-1]] = _xy(w[-1])
            elif w[0].startswith("pot-"):
                pots[w[1]] = _xy(w[1])
            elif w[0].startswith("counter-"):
                counters[w[1]] = _xy(w[1])
        k = Kitchen(dict(sorted(cells.items())), dict(sorted(pots.items())),
                    dict(sorted(counters.items())))
        k.check(grid)
        return k

    def check(self, grid: Sequence[str]) -> None:
        """Every modelled place is the right tile of the grid (the names are the geometry)."""
        def tile(xy: tuple[int, int]) -> str:
            x, y = xy
            return grid[y][x] if 0 <= y < len(grid) and 0 <= x < len(grid[y]) else "?"

        for name, xy in self.cells.items():
            if tile(xy) not in " 12":
                raise HrliError(f"the model's cell {name} is {tile(xy)!r} in the grid, not floor")
        for kind, places in (("pot", self.pots), ("counter", self.counters)):
            for name, xy in places.items():
                if tile(xy) != _TILE[kind]:
                    raise HrliError(
                        f"the model's {kind} {name} is {tile(xy)!r} in the grid, "
                        f"not {_TILE[kind]!r}"
                    )


def abstract_state(
    state: Any, kitchen: Kitchen, delivered: int | None = None
) -> frozenset[str]:
    """The model's atoms for a simulator state (``OvercookedState``).

    ``delivered`` is the size of the soup served by the move that reached
    this state (the model's delivery record).  A cooking soup reads as ready
    (the model has no cooking time); an object on a counter or in a pot that
    the model leaves out has no atom, so it shows as a difference — the
    caller reports it.
    """
    atoms: set[str] = set()
    by_xy = {xy: name for name, xy in kitchen.cells.items()}
    occupied = set()
    for agent, player in zip(kitchen.agents, state.players, strict=True):
        cell = by_xy.get(tuple(player.position), f"<unmodelled {tuple(player.position)}>")
        occupied.add(cell)
        atoms.add(f"(at {agent} {cell})")
        if player.held_object is None:
            atoms.add(f"(hand-empty {agent})")
        else:
            atoms.add(f"(holding {agent} {_item(player.held_object)})")
    for name in kitchen.cells:
        if name not in occupied:
            atoms.add(f"(free {name})")
    objects = dict(state.objects)
    for name, xy in kitchen.pots.items():
        soup = objects.pop(xy, None)
        if soup is None:
            atoms.add(f"(pot-empty {name})")
        elif soup.is_idle:
            atoms.add(f"(pot-onions {name} o{len(soup.ingredients)})")
        else:
            atoms.add(f"(pot-ready {name} o{len(soup.ingredients)})")
    for name, xy in kitchen.counters.items():
        obj = objects.pop(xy, None)
        atoms.add(f"(counter-empty {name})" if obj is None else
                  f"(counter-holds {name} {_item(obj)})")
    for xy, obj in sorted(objects.items()):
        atoms.add(f"(<unmodelled object {_item(obj)} at {xy}>)")
    if delivered is not None:
        atoms.add(f"(delivered o{delivered})")
    return frozenset(atoms)


# ------------------------------------------------------------------ human policies
class HumanPolicy(Protocol):
    """Cook 2: chooses the human's move; sees every move made (its own and the robot's)."""

    def choose(self, ctrl: Controller) -> str:
        """The human's next action (a PDDL action name among ``ctrl.available()``)."""

    def observe(self, action: str) -> None:
        """Told of every move made, the human's own and the robot's."""


class UniformHuman:
    """A human without a task: uniformly at random among the available actions (seeded)."""

    def __init__(self, seed: int | str = 0) -> None:
        self.rng = random.Random(f"hrli-overcooked-human:{seed}")

    def choose(self, ctrl: Controller) -> str:
        """An available action, uniformly at random."""
        actions = ctrl.available()
        return actions[self.rng.randrange(len(actions))]

    def observe(self, action: str) -> None:
        """A uniform human ignores the moves."""
        return None


class ScriptedHuman:
    """A human that plays a fixed list of actions, then waits."""

    def __init__(self, actions: Sequence[str]) -> None:
        self.actions = list(actions)
        self.i = 0

    def choose(self, ctrl: Controller) -> str:
        """The next scripted action, or ``(wait human)`` once the script is played."""
        if self.i < len(self.actions):
            self.i += 1
            return self.actions[self.i - 1]
        return "(wait human)"

    def observe(self, action: str) -> None:
        """A scripted human ignores the moves."""
        return None


class TemplateHuman:
    """The simulated human of the paper's Section V: its own task, compiled with roles swapped.

    It follows its own file (``objective: human``) with
    :class:`hrli.runtime.human.SimulatedHuman` (heeding the robot's feedback
    with probability ``comply``) and tracks that file by the action names of
    every move.
    """

    def __init__(
        self, templates: Templates, seed: int | str = 0, comply: float = 1.0,
        progress: float = 0.0,
    ) -> None:
        if templates.objective != "human":
            raise HrliError(
                f"{templates.path or 'the templates'}: the simulated human needs the human's "
                f"file (objective 'human'), not {templates.objective!r}"
            )
        self.t = templates
        self.tracker = Tracker(templates)
        self.human = SimulatedHuman(templates, seed, comply, progress=progress)

    def choose(self, ctrl: Controller) -> str:
        """The simulated human's choice from its own template, given the robot's feedback now."""
        choice = self.human.choose(self.tracker.vertex, ctrl.feedback().record)
        action = self.t.action[choice.edge]
        return action if action is not None else self.t.edge_name(choice.edge)

    def observe(self, action: str) -> None:
        """Advance the human's own file by the action played."""
        self.tracker.step(action)

    def goal(self) -> bool:
        """Is the human's own task at a goal (the accepting priority of its automaton)?"""
        top = self.t.max_automaton_priority
        return top is not None and top % 2 == 0 and int(
            self.t.priority[self.tracker.vertex]) == top


# ------------------------------------------------------------------ the run
@dataclass(frozen=True)
class Delivery:
    """A soup served in the simulator: by whom, how many onions, the simulator's reward."""

    move: int
    tick: int
    cook: str
    onions: int
    reward: float


@dataclass(frozen=True)
class MoveRecord:
    """One move of hrli's game and the simulator ticks it took."""

    step: int
    player: str
    action: str
    ticks: tuple[Any, ...]  # the cook's own action at each tick
    feedback: tuple[str, ...] = ()
    tunable_feedback: bool = False
    violations: int = 0
    delivered: int | None = None
    robot_goal: bool = False
    human_goal: bool = False


@dataclass
class BridgeRun:
    """What :meth:`OvercookedBridge.run` did: moves, ticks, deliveries, and every tick's state."""

    moves: list[MoveRecord] = field(default_factory=list)
    deliveries: list[Delivery] = field(default_factory=list)
    ticks: int = 0
    reward: float = 0.0
    checks: int = 0  # state comparisons made (one per tick, plus the initial state)
    states: list[Any] = field(default_factory=list)  # the simulator's states, with frames


class OvercookedBridge:
    """:class:`hrli.Controller` as cook 1 in Overcooked-AI's ``OvercookedGridworld``.

    ``grid`` is the layout's grid (rows, with the cooks' digits 1 and 2, as
    ``OvercookedGridworld.from_grid`` takes it); ``params`` the layout's
    other parameters (cooking times, rewards), passed on except the orders,
    which are :data:`ONION_ORDERS`.  ``human`` plays cook 2.  ``record``
    keeps every tick's simulator state (for pictures).
    """

    def __init__(
        self,
        ctrl: Controller,
        grid: Sequence[str],
        human: HumanPolicy,
        *,
        params: Mapping[str, Any] | None = None,
        record: bool = False,
        robot_goal: Callable[[Controller], bool] | None = None,
    ) -> None:
        mdp_module = _simulator()
        self.ctrl = ctrl
        self.grid = [str(r) for r in grid]
        self.human = human
        self.record = record
        self.robot_goal = robot_goal or (lambda c: c.accepting)
        base = {k: v for k, v in (params or {}).items()
                if k not in ("grid", "start_all_orders", "start_bonus_orders")}
        base["start_all_orders"] = ONION_ORDERS
        base["start_bonus_orders"] = []
        try:
            self.mdp = mdp_module.OvercookedGridworld.from_grid(self.grid, base)
        except (AssertionError, ValueError, TypeError) as exc:
            # Overcooked-AI checks the grid and the recipe parameters (e.g. onion_value
            # without tomato_value) with assertions and ValueErrors of its own.
            reason = str(exc) or type(exc).__name__
            raise HrliError(f"Overcooked-AI refuses the layout: {reason}") from None
        self._recipe_class = mdp_module.Recipe
        self.kitchen = Kitchen.from_atoms(ctrl.state, self.grid)
        self.state = self.mdp.get_standard_start_state()
        self.run_record = BridgeRun()
        if record:
            self.run_record.states.append(self.state)
        self._check(frozenset(ctrl.state), None, "the start", None)

    # ---------------------------------------------------------------- checks
    def _check(self, expected: frozenset[str], delivered: int | None, when: str,
               action: str | None, compare_delivered: bool = True) -> None:
        found = abstract_state(self.state, self.kitchen, delivered)
        want = expected
        if not compare_delivered:
            found = frozenset(a for a in found if not a.startswith("(delivered "))
            want = frozenset(a for a in want if not a.startswith("(delivered "))
        self.run_record.checks += 1
        if found != want:
            doing = f" during {action}" if action else ""
            raise StateMismatch(
                f"Overcooked-AI and hrli disagree at {when}{doing} (tick {self.run_record.ticks}):"
                f"\n  only in the simulator: {' '.join(sorted(found - want)) or '-'}"
                f"\n  only in hrli:          {' '.join(sorted(want - found)) or '-'}"
                f"\n  simulator state: {self.state}"
                f"\n  hrli state:      {' '.join(sorted(expected))}"
            )

    # ---------------------------------------------------------------- ticks
    def _tick(self, cook: int, own: Any) -> tuple[int | None, float]:
        """One joint action: ``own`` for ``cook``, stay for the other.  (delivered size, reward)."""
        action = self._sim_actions()
        recipe = self._recipe_class
        if getattr(recipe, "_conf", None) is not self.mdp.recipe_config:
            # Overcooked-AI keeps cooking times and soup values in class attributes of
            # Recipe, set by the last gridworld built; another bridge in this process may
            # have changed them since.
            recipe.configure(self.mdp.recipe_config)
        joint = [action.STAY, action.STAY]
        joint[cook] = own
        before = self.state
        self.state, info = self.mdp.get_state_transition(before, joint)
        self.run_record.ticks += 1
        if self.record:
            self.run_record.states.append(self.state)
        delivered = None
        reward = 0.0
        for i, served in enumerate(info["event_infos"]["soup_delivery"]):
            if served:
                soup = before.players[i].held_object
                delivered = len(soup.ingredients)
                reward = float(info["sparse_reward_by_agent"][i])
                self.run_record.deliveries.append(Delivery(
                    len(self.run_record.moves), self.run_record.ticks,
                    self.kitchen.agents[i], delivered, reward))
        self.run_record.reward += float(sum(info["sparse_reward_by_agent"]))
        return delivered, reward

    @staticmethod
    def _sim_actions() -> Any:
        from overcooked_ai_py.mdp.actions import Action

        return Action

    def apply(self, action: str, before: frozenset[str], after: frozenset[str]) -> list[Any]:
        """Play one hrli move in the simulator; check the state after every tick."""
        act = self._sim_actions()
        w = action_words(action).split()
        schema, cook = w[0], COOK[w[1]]
        player = self.state.players[cook]
        ticks: list[Any] = []
        if schema == "move":
            (x0, y0), (x1, y1) = _xy(w[2]), _xy(w[3])
            if tuple(player.position) != (x0, y0):
                raise StateMismatch(f"{action}: the cook stands on {player.position} in the "
                                    f"simulator, not on {w[2]}")
            ticks.append((x1 - x0, y1 - y0))
        elif schema == "wait":
            ticks.append(act.STAY)
        elif schema in _INTERACTIONS:
            sx, sy = _xy(w[_INTERACTIONS[schema]])
            px, py = player.position
            facing = (sx - px, sy - py)
            if facing not in act.MOTION_ACTIONS or facing == act.STAY:
                raise StateMismatch(f"{action}: {w[_INTERACTIONS[schema]]} is not next to the cook "
                                    f"at {player.position} in the simulator")
            if tuple(player.orientation) != facing:
                # a motion towards a tile that is not floor turns the cook in place
                d, _ = self._tick(cook, facing)
                ticks.append(facing)
                self._check(before, d, f"move {len(self.run_record.moves)}", action,
                            compare_delivered=False)
            if schema == "plate-soup":
                pot = self.state.objects.get((sx, sy))
                waited = 0
                while pot is not None and not pot.is_ready:
                    if waited >= MAX_WAIT_TICKS:
                        raise StateMismatch(f"{action}: the pot at {(sx, sy)} is not ready after "
                                            f"{waited} ticks: {pot}")
                    d, _ = self._tick(cook, act.STAY)
                    ticks.append(act.STAY)
                    waited += 1
                    self._check(before, d, f"move {len(self.run_record.moves)}", action,
                                compare_delivered=False)
                    pot = self.state.objects.get((sx, sy))
            ticks.append(act.INTERACT)
        else:
            raise HrliError(f"{action}: the Overcooked-AI bridge knows no schema {schema!r}")
        delivered, _ = self._tick(cook, ticks[-1])
        self._check(after, delivered, f"move {len(self.run_record.moves)}", action)
        return ticks

    # ---------------------------------------------------------------- the loop
    def step(self) -> MoveRecord:
        """One move of the player to move, played in the simulator and checked."""
        ctrl = self.ctrl
        before = frozenset(ctrl.state)
        player = ctrl.turn
        fb: tuple[str, ...] = ()
        tunable = False
        violations = 0
        if player == "robot":
            action = ctrl.robot()
        else:
            turn_fb = ctrl.feedback()
            fb = tuple(turn_fb.messages)
            tunable = turn_fb.record.tunable
            action = self.human.choose(ctrl)
            violations = len(ctrl.human(action))
        self.human.observe(action)
        after = frozenset(ctrl.state)
        ticks = self.apply(action, before, after)
        delivered = next((int(a[len("(delivered o"):-1]) for a in after
                          if a.startswith("(delivered o")), None)
        human_goal = getattr(self.human, "goal", None)
        rec = MoveRecord(
            len(self.run_record.moves), player, action, tuple(ticks), fb, tunable, violations,
            delivered, bool(self.robot_goal(ctrl)), bool(human_goal()) if human_goal else False,
        )
        self.run_record.moves.append(rec)
        return rec

    def run(self, moves: int, *, soups: int | None = None) -> BridgeRun:
        """Play ``moves`` moves (robot and human), or until ``soups`` soups are served."""
        for _ in range(moves):
            self.step()
            if soups is not None and len(self.run_record.deliveries) >= soups:
                break
        return self.run_record


# ------------------------------------------------------------------ experiments
_LOADED: dict[str, Templates] = {}


def _templates(path: str) -> Templates:
    """Each worker process loads a scenario's files once."""
    from hrli.runtime.controller import load

    if path not in _LOADED:
        _LOADED[path] = load(path)
    return _LOADED[path]


def run_result(ctrl: Controller, bridge: OvercookedBridge, soup: Any, alpha: float,
               seed: int, options: dict[str, Any]) -> Any:
    """The run as hrli.runtime.simulate's RunResult, soups read from the simulator's deliveries."""
    from hrli.runtime.events import StepEvent
    from hrli.runtime.simulate import RunResult, Soup

    t = ctrl.templates
    run = bridge.run_record
    served = {d.move: d for d in run.deliveries}
    result = RunResult(t.path, None, alpha, seed, options)
    for move, rec in zip(ctrl.history, run.moves, strict=True):
        d = served.get(move.step)
        s_robot = s_human = None
        if d is not None and soup is not None:
            s_robot = soup.meets("robot", d.onions, rec.robot_goal)
            s_human = soup.meets("human", d.onions, rec.human_goal)
            result.soups.append(Soup(move.step, d.onions, s_robot, s_human))
        fb = move.feedback
        record = fb.record if fb is not None else None
        result.events.append(StepEvent(
            step=move.step,
            mover=move.player,
            vertex=int(t.vertex_id[move.vertex]),
            state=move.state,
            action=t.action[move.edge],
            edge=move.edge,
            next_state=move.next_state,
            alpha=alpha,
            frequency=round(move.frequency, 6),
            feedback_on=move.feedback_on,
            feedback=tuple(record.messages) if record is not None else (),
            requested=tuple(record.requested) if record is not None else (),
            prohibited=tuple(record.prohibited) if record is not None else (),
            unsafe=tuple(record.unsafe) if record is not None else (),
            complied=move.complied,
            violations=tuple(v.to_json() for v in move.violations),
            tier=move.tier,
            robot_goal=rec.robot_goal,
            human_goal=rec.human_goal,
            soup=d.onions if d is not None else None,
            soup_robot=s_robot,
            soup_human=s_human,
        ))
    return result


@dataclass(frozen=True)
class EnvironmentRunner:
    """Plays one experiment run (hrli.runtime.experiment.Job) in Overcooked-AI's simulator.

    A picklable callable for ``main_experiment(runner=...)``: the layout's
    grid and parameters travel with it to the worker processes.
    """

    grid: tuple[str, ...]
    params: tuple[tuple[str, Any], ...] = ()

    def __call__(self, job: Any) -> Any:
        from hrli.runtime.experiment import run_row

        rt = _templates(job.robot_file)
        ht = _templates(job.human_file)
        alpha = job.alpha if job.alpha is not None else 1.0
        ctrl = Controller(
            rt, alpha=alpha, seed=job.seed, window=job.window, live_rule=job.live_rule,
            feedback=job.variant != "no-feedback", adaptive=job.variant != "non-adaptive",
            progress=job.progress,
        )
        human = TemplateHuman(ht, seed=job.seed, comply=job.comply, progress=job.human_progress)
        bridge = OvercookedBridge(ctrl, self.grid, human, params=dict(self.params))
        bridge.run(job.max_moves, soups=job.soups if job.scenario.soup is not None else None)
        options = {"environment": "overcooked-ai", "ticks": bridge.run_record.ticks,
                   "reward": bridge.run_record.reward}
        result = run_result(ctrl, bridge, job.scenario.soup, alpha, job.seed, options)
        result.status = "stopped" if len(result.events) < job.max_moves else "max_moves"
        return run_row(job, result)


# ------------------------------------------------------------------ pictures
def render(
    states: Sequence[Any],
    grid: Sequence[str],
    path: str,
    *,
    hud: Sequence[Mapping[str, Any]] | None = None,
    every: int = 1,
    max_frames: int | None = None,
    tile_size: int = 45,
    frame_ms: int = 150,
) -> int:
    """Draw simulator states with Overcooked-AI's own ``StateVisualizer``; returns the frame count.

    ``path`` ending in ``.gif`` gets an animated GIF (one frame per
    ``every``-th tick); ``.png`` a strip of the frames side by side.  The
    file is written through a temporary file and a rename.  pygame draws
    off-screen (SDL's dummy video driver), so no display is needed.
    """
    import contextlib
    import io
    import os

    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    _simulator()
    from hrli.envs import require

    with contextlib.redirect_stderr(io.StringIO()):
        pygame = require("pygame", "overcooked", "pictures of a run")
        visualizer = require("overcooked_ai_py.visualization.state_visualizer", "overcooked",
                             "pictures of a run")
    Image = require("PIL.Image", "overcooked", "pictures of a run")
    from hrli.fileio import write_bytes_atomic

    if not path.endswith((".gif", ".png")):
        raise HrliError(f"{path}: a picture is a .gif (animated) or a .png (a strip of frames)")
    if every < 1:
        raise HrliError(f"every must be at least 1, not {every}")
    picked = list(range(0, len(states), every))
    if picked and picked[-1] != len(states) - 1:
        picked.append(len(states) - 1)  # always the final state
    if max_frames is not None:
        picked = picked[:max_frames]
    if not picked:
        raise HrliError("no state to draw")
    terrain = [[" " if c in "12" else c for c in row] for row in grid]
    vis = visualizer.StateVisualizer(tile_size=tile_size, is_rendering_hud=hud is not None)
    frames = []
    for i in picked:
        data = dict(hud[i]) if hud is not None and i < len(hud) else None
        surface = vis.render_state(states[i], grid=terrain, hud_data=data)
        raw = pygame.image.tobytes(surface, "RGB")
        frames.append(Image.frombytes("RGB", surface.get_size(), raw))
    buf = io.BytesIO()
    if path.endswith(".gif"):
        frames[0].save(buf, format="GIF", save_all=True, append_images=frames[1:],
                       duration=frame_ms, loop=0)
    else:
        w, h = frames[0].size
        strip = Image.new("RGB", (w * len(frames), h), (155, 101, 0))
        for k, frame in enumerate(frames):
            strip.paste(frame, (k * w, 0))
        strip.save(buf, format="PNG")
    write_bytes_atomic(path, buf.getvalue())
    return len(frames)
