"""The robot in Overcooked-AI's simulator (hrli.envs.overcooked), cramped room and a new layout.

The bridge needs the extra hrli[overcooked]; the dev extra (make test) installs it, so these
tests run wherever the suite runs, and fail rather than skip without it.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import pytest

import hrli
from hrli.cli import main
from hrli.domains import overcooked_ai as oa
from hrli.envs.overcooked import (
    OvercookedBridge,
    ScriptedHuman,
    StateMismatch,
    TemplateHuman,
    UniformHuman,
    abstract_state,
    render,
)
from hrli.errors import HrliError

ROOT = Path(__file__).resolve().parents[1]
GALLEY = ROOT / "tests" / "data" / "overcooked" / "galley.layout"
#: Overcooked-AI's reward for a soup that is an order, when the layout sets no values
#: (overcooked_ai_py Recipe.value): every soup the bridge serves is an order.
DEFAULT_SOUP_REWARD = 20.0


def _compile(directory: Path, scenario: str, objective: str) -> hrli.Templates:
    result = hrli.compile(str(directory / "domain.pddl"), str(directory / "problem.pddl"),
                          str(directory / f"task-{scenario}.ltl"), objective=objective)
    return hrli.load(result.document(timings=False))


@pytest.fixture(scope="module")
def cramped() -> dict[str, hrli.Templates]:
    d = ROOT / "domains" / "cramped_room"
    return {"robot": _compile(d, "incompatible", "robot"),
            "human": _compile(d, "incompatible", "human")}


@pytest.fixture(scope="module")
def galley() -> tuple[oa.Layout, dict[str, hrli.Templates]]:
    layout = oa.read_layout(GALLEY)
    with tempfile.TemporaryDirectory() as work:
        oa.write_domain(oa.model(layout), work)
        files = {o: _compile(Path(work), "compatible", o) for o in ("robot", "human")}
    return layout, files


def _bridge(t: dict[str, hrli.Templates], layout: oa.Layout, seed: int = 1,
            progress: float = 0.9, **kw: Any) -> OvercookedBridge:
    ctrl = hrli.Controller(t["robot"], alpha=0.05, seed=seed, progress=progress)
    human = TemplateHuman(t["human"], seed=seed, progress=progress)
    return OvercookedBridge(ctrl, layout.grid, human, params=layout.params, **kw)


def test_500_moves_on_the_cramped_room_without_a_mismatch(cramped: dict[str, Any]) -> None:
    layout = oa.bundled_layout("cramped_room")
    bridge = _bridge(cramped, layout)
    run = bridge.run(500)
    assert len(run.moves) == 500
    # one check before the first tick and one after every tick; a mismatch would have raised
    assert run.checks == run.ticks + 1
    assert run.ticks >= 500
    assert run.deliveries, "goal-directed cooks serve soups in 500 moves"
    assert all(d.reward == DEFAULT_SOUP_REWARD for d in run.deliveries)
    assert run.reward == DEFAULT_SOUP_REWARD * len(run.deliveries)
    # the simulator's deliveries are the model's: a (delivered oK) move for each, same size
    model_soups = [(r.step, r.delivered) for r in run.moves if r.delivered is not None]
    assert model_soups == [(d.move, d.onions) for d in run.deliveries]
    # turning before an interaction and waiting for the pot happened in this run
    kinds = {(r.action.split()[0][1:], len(r.ticks) > 1) for r in run.moves}
    assert ("pick-onion", True) in kinds
    waits = [r for r in run.moves if r.action.startswith("(plate-soup") and len(r.ticks) > 2]
    assert waits, "some soup was still cooking when the robot or the human came to plate it"


def test_the_start_state_reads_back_as_the_problems_init(cramped: dict[str, Any]) -> None:
    layout = oa.bundled_layout("cramped_room")
    bridge = _bridge(cramped, layout)
    atoms = abstract_state(bridge.state, bridge.kitchen)
    assert atoms == {
        "(at robot c12)", "(at human c31)", "(free c11)", "(free c21)", "(free c22)",
        "(free c32)", "(hand-empty robot)", "(hand-empty human)", "(pot-empty pot20)",
        "(counter-empty counter23)",
    }


def test_a_changed_simulator_state_is_a_mismatch_naming_both(cramped: dict[str, Any]) -> None:
    layout = oa.bundled_layout("cramped_room")
    bridge = _bridge(cramped, layout, progress=0.0)
    bridge.run(6)
    # someone outside the model puts an onion on a counter hrli leaves out
    from overcooked_ai_py.mdp.overcooked_mdp import ObjectState

    bridge.state.add_object(ObjectState("onion", (0, 2)))
    with pytest.raises(StateMismatch) as err:
        bridge.step()
    text = str(err.value)
    assert "only in the simulator: (<unmodelled object onion at (0, 2)>)" in text
    assert "simulator state:" in text and "hrli state:" in text and "(at robot" in text


def test_an_unavailable_human_action_changes_nothing(cramped: dict[str, Any]) -> None:
    layout = oa.bundled_layout("cramped_room")
    ctrl = hrli.Controller(cramped["robot"], alpha=0.05, seed=3)
    bridge = OvercookedBridge(ctrl, layout.grid, ScriptedHuman(["(move human c31 c11)"]))
    ticks = bridge.run_record.ticks
    with pytest.raises(HrliError):
        bridge.step()  # c31 and c11 are not neighbours
    assert bridge.run_record.ticks == ticks and not bridge.run_record.moves


def test_500_moves_on_a_layout_the_generator_was_not_written_for(
    galley: tuple[oa.Layout, dict[str, Any]],
) -> None:
    layout, files = galley
    run = _bridge(files, layout, seed=2).run(500)
    assert len(run.moves) == 500 and run.checks == run.ticks + 1
    assert run.deliveries and all(d.reward == DEFAULT_SOUP_REWARD for d in run.deliveries)
    # the layout's own cooking time (5 ticks) is the simulator's: no wait is longer
    for r in run.moves:
        if r.action.startswith("(plate-soup"):
            assert len(r.ticks) <= 2 + 5


def test_a_uniform_human_on_the_cramped_room(cramped: dict[str, Any]) -> None:
    layout = oa.bundled_layout("cramped_room")
    ctrl = hrli.Controller(cramped["robot"], alpha=0.05, seed=5)
    run = OvercookedBridge(ctrl, layout.grid, UniformHuman(5)).run(300)
    assert len(run.moves) == 300 and run.checks == run.ticks + 1


def test_pictures_gif_and_png_strip(cramped: dict[str, Any], tmp_path: Path) -> None:
    from PIL import Image

    layout = oa.bundled_layout("cramped_room")
    bridge = _bridge(cramped, layout, record=True)
    run = bridge.run(20)
    assert len(run.states) == run.ticks + 1
    gif = tmp_path / "run.gif"
    n = render(run.states, layout.grid, str(gif), every=2)
    with Image.open(gif) as im:
        assert im.n_frames == n
        width, height = im.size
    assert (width, height) == (5 * 45, 4 * 45)  # 5 x 4 tiles of 45 pixels
    png = tmp_path / "run.png"
    assert render(run.states, layout.grid, str(png), max_frames=4) == 4
    with Image.open(png) as im:
        assert im.size == (4 * width, height)
    with pytest.raises(HrliError, match=r"\.gif"):
        render(run.states, layout.grid, str(tmp_path / "run.jpg"))


def test_cli_run_draws_a_picture(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "fc.gif"
    assert main(["overcooked", "run", "forced_coordination", "incompatible", "--moves", "60",
                 "-o", str(out), "--every", "3"]) == 0
    text = capsys.readouterr().out
    assert "moves 60" in text and "every one equal to hrli's" in text
    assert out.stat().st_size > 0


def test_two_bridges_keep_their_own_cooking_times(
    cramped: dict[str, Any], galley: tuple[oa.Layout, dict[str, Any]]
) -> None:
    """Overcooked-AI's recipe settings are class-wide; each bridge restores its own per tick."""
    layout, files = galley
    first = _bridge(files, layout, seed=2)  # cook_time 5
    second = _bridge(cramped, oa.bundled_layout("cramped_room"))  # the default, 20 ticks
    del second
    run = first.run(300)
    assert all(len(r.ticks) <= 2 + 5 for r in run.moves if r.action.startswith("(plate-soup"))


def test_experiment_in_the_simulator(tmp_path: Path) -> None:
    out = tmp_path / "exp"
    assert main(["experiment", "overcooked", "--layout", "forced_coordination", "--out", str(out),
                 "--runs", "1", "--alphas", "0", "--max-moves", "60", "--workers", "1",
                 "--scenarios", "identical", "--progress", "0.9",
                 "--human-progress", "0.9"]) == 0
    import csv

    rows = list(csv.DictReader((out / "runs.csv").open()))
    assert sorted(r["variant"] for r in rows) == ["adaptive", "no-feedback", "non-adaptive"]
    assert all(r["scenario"] == "identical" and int(r["moves"]) <= 60 for r in rows)
    assert (out / "summary.csv").exists() and (out / "fig_overcooked_identical.png").exists()


def test_parameters_the_simulator_refuses_are_a_user_error(cramped: dict[str, Any]) -> None:
    layout = oa.bundled_layout("cramped_room")
    ctrl = hrli.Controller(cramped["robot"], alpha=0.05, seed=1)
    # Overcooked-AI wants onion_value and tomato_value together
    with pytest.raises(HrliError, match="Overcooked-AI refuses the layout: Must specify both"):
        OvercookedBridge(ctrl, layout.grid, UniformHuman(1), params={"onion_value": 3})
