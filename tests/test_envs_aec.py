"""hrli.envs.TemplateEnv: PettingZoo's own API test, masks, rewards, seeding, rendering.

Masks and rewards are checked against the templates file's arrays and the
task's meaning, not against the controller: the mask against the edges'
``unsafe``/``co_live`` marks at the vertex, the gridworld rewards against the
tasks ``G F (adj & major)`` (robot) and ``G F diag`` (human) evaluated on the
blocks on the board.
"""

from __future__ import annotations

import contextlib
import io
import random
import subprocess
import sys
import warnings
from typing import Any

import numpy as np
import pytest

import hrli

pytest.importorskip("pettingzoo", reason="PettingZoo (extra 'pettingzoo') is not installed")

from pettingzoo.test import api_test  # noqa: E402

from hrli.envs import TemplateEnv  # noqa: E402
from hrli.envs.render import BLUE, RED, TILE  # noqa: E402


@pytest.fixture(scope="module")
def grid(compiled_gridworld: tuple[str, str]) -> Any:
    return hrli.load(compiled_gridworld[0])


@pytest.fixture(scope="module")
def grid_human(compiled_gridworld: tuple[str, str]) -> Any:
    return hrli.load(compiled_gridworld[1])


@pytest.fixture(scope="module")
def kitchen(compile_domain: Any) -> Any:
    """The Overcooked kitchen (the small problem, compiled once per run for several tests)."""
    return hrli.load(compile_domain("overcooked", "problem-small.pddl", "task-compatible.ltl")[0])


def _api_test(env: TemplateEnv, cycles: int = 300) -> None:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning of the API test is a failure, but:
        # PettingZoo recommends names like player_0; the game's players are robot and human.
        warnings.filterwarnings("ignore", message="We recommend agents to be named")
        api_test(env, num_cycles=cycles)
    assert "Passed API test" in out.getvalue()


@pytest.mark.parametrize("domain", ["gridworld", "overcooked"])
def test_pettingzoo_api_test(domain: str, grid: Any, kitchen: Any) -> None:
    _api_test(TemplateEnv(grid if domain == "gridworld" else kitchen, seed=0))


def test_api_test_with_the_human_file_and_with_the_adaptive_robot(
        grid: Any, grid_human: Any) -> None:
    _api_test(TemplateEnv(grid, grid_human, seed=1))
    _api_test(TemplateEnv(grid, seed=2, adaptive_robot=True))


def _rollout(env: TemplateEnv, seed: int, steps: int) -> list[Any]:
    env.reset(seed=seed)
    trace: list[Any] = []
    for agent in env.agent_iter(max_iter=steps):
        obs, reward, term, trunc, info = env.last()
        action = None if term or trunc else env.action_space(agent).sample(obs["action_mask"])
        trace.append((agent, None if action is None else int(action), reward,
                      obs["observation"].tobytes(), info["available"]))
        env.step(action)
    return trace


def test_a_seeded_random_rollout_is_reproducible(grid: Any) -> None:
    a = _rollout(TemplateEnv(grid, max_moves=200), 7, 400)
    b = _rollout(TemplateEnv(grid, max_moves=200), 7, 400)
    c = _rollout(TemplateEnv(grid, max_moves=200), 8, 400)
    assert a == b
    assert a != c
    assert len(a) == 202  # 200 moves, then each agent's final step(None)
    # the adaptive robot's choices are seeded too
    d = _rollout(TemplateEnv(grid, adaptive_robot=True, max_moves=100), 3, 300)
    e = _rollout(TemplateEnv(grid, adaptive_robot=True, max_moves=100), 3, 300)
    assert d == e


def _occupied(atoms: list[str]) -> set[str]:
    return {a.split()[1].rstrip(")") for a in atoms if a.startswith(("(red ", "(blue "))}


def _robot_goal(atoms: list[str]) -> bool:
    """G F (adj & major) of domains/gridworld/task.ltl, on the board."""
    occ = _occupied(atoms)

    def neighbours(c: str) -> list[str]:
        r, k = int(c[1]), int(c[2])
        return [f"c{r + dr}{k + dk}" for dr, dk in ((0, 1), (1, 0), (0, -1), (-1, 0))
                if 1 <= r + dr <= 3 and 1 <= k + dk <= 3]

    return len(occ) >= 4 and not any(n in occ for c in occ for n in neighbours(c))


def _human_goal(atoms: list[str]) -> bool:
    occ = _occupied(atoms)
    return {"c11", "c22", "c33"} <= occ or {"c13", "c22", "c31"} <= occ


def test_masks_infos_and_rewards_follow_the_files(grid: Any, grid_human: Any) -> None:
    env = TemplateEnv(grid, grid_human, max_moves=300)
    env.reset(seed=4)
    rng = random.Random(4)
    robot_goals = human_goals = 0
    for agent in env.agent_iter(max_iter=400):
        obs, reward, term, trunc, info = env.last()
        if term or trunc:
            env.step(None)
            continue
        own = grid if agent == "robot" else grid_human
        tpl = own.template(agent)
        # the vertex of this state in the agent's own file
        v = env.ctrl.vertex if agent == "robot" else env._human_tracker.vertex  # type: ignore
        edges = [int(e) for e in own.out_edges(v)]
        names = [own.action[e] for e in edges]
        assert info["available"] == names
        allowed = [not tpl.unsafe[e] and not tpl.co_live[e] for e in edges]
        mask = obs["action_mask"]
        assert mask.dtype == np.int8 and mask.shape == (env.n_actions,)
        if any(allowed):
            assert info["mask_tier"] == 1
            assert mask[: len(edges)].tolist() == [int(x) for x in allowed]
        assert not mask[len(edges):].any()
        assert info["unsafe"] == [n for n, e in zip(names, edges, strict=True) if tpl.unsafe[e]]
        # the observation's atoms are the state's
        atoms = [a for a, bit in zip(env.atoms, obs["observation"], strict=False) if bit]
        assert atoms == env.ctrl.state
        # a random action, taken against the mask now and then
        action = rng.randrange(len(edges))
        env.step(action)
        if env.agents:
            state = env.ctrl.state
            assert env.rewards["robot"] == float(_robot_goal(state))
            assert env.rewards["human"] == float(_human_goal(state))
            robot_goals += _robot_goal(state)
            human_goals += _human_goal(state)
    assert robot_goals and human_goals  # the check was not vacuous


def test_the_adaptive_robot_moves_inside_the_env(grid: Any) -> None:
    env = TemplateEnv(grid, adaptive_robot=True, alpha=0.0, max_moves=200)
    env.reset(seed=5)
    assert env.agents == ["human"]
    rng = random.Random(5)
    feedback_on = 0
    for _ in env.agent_iter(max_iter=300):
        obs, reward, term, trunc, info = env.last()
        if term or trunc:
            env.step(None)
            continue
        feedback_on += info["feedback"]["on"] and bool(info["feedback"]["messages"])
        env.step(rng.randrange(len(info["available"])))
    moves = env.ctrl.history
    assert len(moves) == 200
    robot = [m for m in moves if m.player == "robot"]
    assert len(robot) == 100
    for m in robot:  # each robot move was allowed by Π_r where it was taken
        assert not grid.robot.unsafe[m.edge] and not grid.robot.co_live[m.edge]
        assert m.action in [grid.action[e] for e in grid.out_edges(m.vertex)]
    assert feedback_on > 0, "alpha = 0 and a random human: the robot asks for something"


def test_an_unavailable_index_is_refused_and_changes_nothing(grid: Any) -> None:
    env = TemplateEnv(grid, seed=0)
    env.reset(seed=0)
    before = env.observe(env.agent_selection)
    with pytest.raises(ValueError, match="not available here"):
        env.step(env.n_actions + 3)
    assert env.ctrl.history == [] or len(env.ctrl.history) == 0
    after = env.observe(env.agent_selection)
    assert all(np.array_equal(before[k], after[k]) for k in before)


def test_the_human_file_must_be_the_humans(grid: Any) -> None:
    with pytest.raises(hrli.HrliError, match="objective 'human'"):
        TemplateEnv(grid, grid)


def test_render_ansi_and_rgb(grid: Any, kitchen: Any) -> None:
    env = TemplateEnv(grid, render_mode="ansi")
    env.reset(seed=1)
    env.step(0)  # the human places a red block on the first cell offered
    text = env.render()
    assert isinstance(text, str) and "(red c11)" in text and "the robot to move" in text

    env = TemplateEnv(grid, render_mode="rgb_array")
    env.reset(seed=1)
    env.step(0)
    img = env.render()
    assert isinstance(img, np.ndarray) and img.dtype == np.uint8 and img.shape == (96, 96, 3)
    assert tuple(img[TILE // 2, TILE // 2]) == RED  # c11: row 1, column 1
    env.step(0)
    img = env.render()
    (blue,) = _occupied([a for a in env.ctrl.state if a.startswith("(blue")])
    r, c = int(blue[1]) - 1, int(blue[2]) - 1
    assert tuple(img[r * TILE + TILE // 2, c * TILE + TILE // 2]) == BLUE

    env = TemplateEnv(kitchen, render_mode="rgb_array")
    env.reset(seed=1)
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3 and img.shape[0] % TILE == 0
    assert (img == RED).all(axis=2).any() and (img == BLUE).all(axis=2).any()  # both agents
    with pytest.warns(UserWarning, match="without a render_mode"):
        assert TemplateEnv(grid).render() is None  # no render_mode: a warning, no frame


def test_without_the_extra_the_message_names_it() -> None:
    code = ("import sys; sys.modules['pettingzoo'] = None\n"
            "import hrli.envs\n"
            "try:\n    hrli.envs.TemplateEnv\n"
            "except hrli.envs.MissingExtra as e:\n    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    assert "pip install 'hrli[pettingzoo]'" in out.stdout, out.stderr
