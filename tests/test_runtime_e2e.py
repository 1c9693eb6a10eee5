"""End to end: PDDL + task -> hrli compile (both objectives) -> runtime.

The bundled domains are compiled once per run (``tests/conftest.py``).  The
property checked is
the paper's guarantee (Prop. 2 with Section IV-C): when the human heeds the
feedback, the robot's Büchi task is met again and again.
"""

from __future__ import annotations

from collections.abc import Callable

import pytest

from hrli.runtime.readings import Recipe, SoupSpec
from hrli.runtime.simulate import SoupsDelivered, simulate


def test_gridworld_robot_goal_met_repeatedly(compiled_gridworld: tuple[str, str]) -> None:
    rf, hf = compiled_gridworld
    r = simulate(rf, hf, alpha=0.0, seed=1, max_moves=400, comply=1.0)
    goals = [e.step for e in r.events if e.robot_goal]
    assert len(goals) >= 5, r.summary()
    assert goals[-1] >= 200  # not only early on: again in the second half
    assert all(e.tier == 1 for e in r.events if e.mover == "robot")  # stays in the region


@pytest.mark.parametrize(("scenario", "robot"), [("identical", Recipe("==", 3)),
                                                 ("incompatible", Recipe("==", 3))])
def test_small_overcooked_robot_recipe_met_repeatedly(
    compile_domain: Callable[[str, str, str], tuple[str, str]], scenario: str, robot: Recipe
) -> None:
    rf, hf = compile_domain("overcooked", "problem-small.pddl", f"task-{scenario}.ltl")
    spec = SoupSpec(robot, Recipe("==", 3 if scenario == "identical" else 2))
    r = simulate(rf, hf, alpha=0.0, seed=2, max_moves=600, comply=1.0, soup=spec,
                 stop=SoupsDelivered(10))
    robot_soups = [s for s in r.soups if s.robot]
    assert len(robot_soups) >= 2, r.summary()
    assert robot_soups[-1].step > r.soups[0].step  # again, not only once
