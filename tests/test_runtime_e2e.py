"""End to end: PDDL + task -> hrli compile (both objectives) -> runtime.

Both objectives are compiled from one grounding (hrli.driver.compile_pair)
and handed to the runtime as files.  The property checked is
the paper's guarantee (Prop. 2 with Section IV-C): when the human heeds the
feedback, the robot's Büchi task is met again and again.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from hrli.driver import compile_pair
from hrli.runtime.simulate import Recipe, SoupsDelivered, SoupSpec, simulate

ROOT = Path(__file__).resolve().parents[1]


def _compile(tmp_path: Path, domain: Path, problem: Path, task: Path) -> tuple[str, str]:
    robot, human = compile_pair([str(domain), str(problem), str(task)])
    assert human is not None
    rf, hf = str(tmp_path / "robot.json"), str(tmp_path / "human.json")
    robot.save(rf)
    human.save(hf)
    return rf, hf


def test_gridworld_robot_goal_met_repeatedly(tmp_path: Path) -> None:
    g = ROOT / "domains" / "gridworld"
    rf, hf = _compile(tmp_path, g / "domain.pddl", g / "problem.pddl", g / "task.ltl")
    r = simulate(rf, hf, alpha=0.0, seed=1, max_moves=400, comply=1.0)
    goals = [e.step for e in r.events if e.robot_goal]
    assert len(goals) >= 5, r.summary()
    assert goals[-1] >= 200  # not only early on: again in the second half
    assert all(e.tier == 1 for e in r.events if e.mover == "robot")  # stays in the region


def _overcooked_task(name: str) -> Path:
    return ROOT / "domains" / "overcooked" / f"task-{name}.ltl"


@pytest.mark.parametrize(("scenario", "robot"), [("identical", Recipe("==", 3)),
                                                 ("incompatible", Recipe("==", 3))])
def test_small_overcooked_robot_recipe_met_repeatedly(
    tmp_path: Path, scenario: str, robot: Recipe
) -> None:
    oc = ROOT / "domains" / "overcooked"
    rf, hf = _compile(tmp_path, oc / "domain.pddl", oc / "problem-small.pddl",
                      _overcooked_task(scenario))
    spec = SoupSpec(robot, Recipe("==", 3 if scenario == "identical" else 2))
    r = simulate(rf, hf, alpha=0.0, seed=2, max_moves=600, comply=1.0, soup=spec,
                 stop=SoupsDelivered(10))
    robot_soups = [s for s in r.soups if s.robot]
    assert len(robot_soups) >= 2, r.summary()
    assert robot_soups[-1].step > r.soups[0].step  # again, not only once
