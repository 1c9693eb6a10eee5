"""Simulated human, the interaction loop, event logs and the experiment driver."""

from __future__ import annotations

import csv
import json
from collections import Counter
from pathlib import Path

import pytest
import runtime_games as G

from hrli.errors import HrliError
from hrli.runtime.events import read_events, read_log
from hrli.runtime.experiment import Scenario, main_experiment
from hrli.runtime.feedback import Feedback
from hrli.runtime.human import SimulatedHuman
from hrli.runtime.readings import Recipe, SoupSpec
from hrli.runtime.replay import replay
from hrli.runtime.simulate import (
    SoupsDelivered,
    format_trace,
    main_simulate,
    simulate,
)
from hrli.runtime.templates import load_templates


@pytest.fixture()
def fork_files(tmp_path: Path) -> tuple[str, str, str]:
    return (G.write(G.fork_doc(), tmp_path / "fork.robot.json"),
            G.write(G.fork_human_doc(compliant=True), tmp_path / "fork.human.json"),
            G.write(G.fork_human_doc(compliant=False), tmp_path / "fork.free.json"))


# ---------------------------------------------------------------- human
def test_human_acts_within_its_own_template() -> None:
    t = load_templates(G.fork_human_doc(compliant=False))
    h = SimulatedHuman(t, rng_seed=5)
    counts = Counter(t.action[h.choose(t.initial).edge] for _ in range(3000))
    # Its template: smash c11 unsafe, nothing else constrained -> 3 actions, 1/3 each.
    assert set(counts) == {G.GOOD, G.BAD, G.IDLE}
    assert all(c / 3000 > 0.28 for c in counts.values())


def test_human_heeds_feedback_with_probability_comply() -> None:
    t = load_templates(G.fork_human_doc(compliant=False))
    fb = Feedback(requested=("remove-red c22",), messages=("please remove-red c22",))
    always = SimulatedHuman(t, 1, comply=1.0)
    assert {t.action[always.choose(t.initial, fb).edge] for _ in range(200)} == {G.BAD}
    never = SimulatedHuman(t, 1, comply=0.0)
    picks = [never.choose(t.initial, fb) for _ in range(600)]
    assert all(p.complied is False for p in picks)
    assert {t.action[p.edge] for p in picks} == {G.GOOD, G.BAD, G.IDLE}
    half = SimulatedHuman(t, 2, comply=0.5)
    heeded = sum(bool(half.choose(t.initial, fb).complied) for _ in range(2000))
    assert 0.45 < heeded / 2000 < 0.55  # Binomial(2000, 1/2): 4.5 standard deviations
    # Never a named-unsafe action, even when it is also requested.
    fb2 = Feedback(requested=("smash c11", "place-red c13"), prohibited=("smash c11",),
                   unsafe=("smash c11",), messages=("x",))
    assert {t.action[always.choose(t.initial, fb2).edge] for _ in range(100)} == {G.GOOD}
    # Only prohibitions: own template minus the prohibited actions.
    fb3 = Feedback(prohibited=("wait human",), messages=("please do not wait human",))
    assert {t.action[always.choose(t.initial, fb3).edge] for _ in range(300)} == {G.GOOD, G.BAD}


# ---------------------------------------------------------------- simulate
def test_compliant_human_gets_no_tunable_feedback(fork_files: tuple[str, str, str]) -> None:
    robot, human, _ = fork_files
    r = simulate(robot, human, alpha=0.0, seed=4, max_moves=400)
    assert r.moves == 400
    assert all(not e.tunable_feedback for e in r.events)
    assert all(e.violations == () for e in r.events)
    # Only the unsafe warning, at every human turn (always named).
    assert all(e.feedback == ("please do not smash c11",) for e in r.events if e.mover == "human")
    # The human places red c13 at every turn: the robot's goal every second move.
    assert r.robot_goal_frequency == pytest.approx(0.5)


def test_feedback_steers_a_random_human(fork_files: tuple[str, str, str]) -> None:
    robot, _, free = fork_files
    with_fb = simulate(robot, free, alpha=0.0, seed=1, max_moves=400)
    without = simulate(robot, free, alpha=0.0, seed=1, max_moves=400, feedback=False)
    assert with_fb.tunable_feedback_frequency > 0
    assert without.feedback_frequency == 0.0
    # Without feedback the free human places c13 at about 1/3 of its turns
    # (goal frequency 1/6 of moves); with α = 0 and full compliance, after the
    # first violation it is asked for place-red c13 for the next 100 turns.
    assert without.robot_goal_frequency < 0.25
    assert with_fb.robot_goal_frequency > 0.4


def test_seeded_runs_reproduce_exactly(fork_files: tuple[str, str, str], tmp_path: Path) -> None:
    robot, _, free = fork_files
    a = simulate(robot, free, alpha=0.05, seed=9, max_moves=200, log=tmp_path / "a.jsonl")
    b = simulate(robot, free, alpha=0.05, seed=9, max_moves=200, log=tmp_path / "b.jsonl")
    c = simulate(robot, free, alpha=0.05, seed=10, max_moves=200)
    assert a.events == b.events
    assert (tmp_path / "a.jsonl").read_bytes() == (tmp_path / "b.jsonl").read_bytes()
    assert [e.action for e in a.events] != [e.action for e in c.events]


def test_events_round_trip_and_replay(fork_files: tuple[str, str, str], tmp_path: Path) -> None:
    robot, _, free = fork_files
    log = tmp_path / "logs" / "run.jsonl"
    r = simulate(robot, free, alpha=0.02, seed=3, max_moves=120, log=log, log_atoms=True)
    assert read_events(log) == r.events
    head, _, _ = read_log(log)
    assert head["kind"] == "run" and head["alpha"] == 0.02 and head["seed"] == 3
    t = load_templates(robot)
    # The log keeps the templates it was played on beside it, named by content hash.
    assert head["robot_sha256"] == t.digest
    assert (log.parent / head["robot_file"]).read_bytes() == Path(robot).read_bytes()
    report = replay(str(log))
    assert report.ok, report.mismatches
    assert len(report.events) == 120
    assert all(ev.atoms == t.atoms(ev.next_state) for ev in r.events)
    # A tampered log is caught.
    lines = log.read_text().splitlines()
    doc = json.loads(lines[3])
    doc["action"] = "(zz)"
    lines[3] = json.dumps(doc)
    bad = log.parent / "bad.jsonl"
    bad.write_text("\n".join(lines) + "\n")
    report = replay(str(bad))
    assert not report.ok
    assert any("'(zz)'" in m for m in report.mismatches), report.mismatches
    assert len(report.events) == 2  # replayed up to the forged move, not beyond
    (tmp_path / "junk.jsonl").write_text("{}\n")
    with pytest.raises(HrliError, match="not an hrli event"):
        read_events(tmp_path / "junk.jsonl")


def test_failed_run_leaves_no_log(fork_files: tuple[str, str, str], tmp_path: Path) -> None:
    robot, _, _ = fork_files
    other = G.fork_doc()
    other["objective"] = "robot"  # wrong objective for the human's file
    with pytest.raises(HrliError, match="objective 'human'"):
        simulate(robot, other, alpha=0.1, seed=0, max_moves=5, log=tmp_path / "x.jsonl")
    assert list(tmp_path.glob("x.jsonl")) == [] and list(tmp_path.glob(".hrli-*")) == []


def test_soups_are_read_from_atoms_and_runs_stop(tmp_path: Path) -> None:
    robot_doc, human_doc = G.kitchen_docs()
    spec = SoupSpec(Recipe("==", 3), Recipe("<=", 2))
    r = simulate(robot_doc, human_doc, alpha=1.0, seed=2, max_moves=500,
                 stop=SoupsDelivered(10), soup=spec)
    # Every human move delivers; the 10th soup comes with move 19 (moves 1, 3, …, 19).
    assert r.status == "stopped" and len(r.soups) == 10 and r.moves == 19
    for s in r.soups:
        assert s.onions in (2, 3)
        assert s.robot == (s.onions == 3) and s.human == (s.onions == 2)
    assert r.both_pct == 0.0
    assert r.robot_pct is not None and r.human_pct is not None
    assert r.robot_pct + r.human_pct == pytest.approx(100.0)
    text = format_trace(r)
    assert "soup of 3 onions meets robot" in text or "soup of 2 onions meets human" in text
    assert "# 10 soups" in text


def test_recipes() -> None:
    assert Recipe("==", 3).accepts(3) and not Recipe("==", 3).accepts(2)
    assert Recipe(">=", 2).accepts(3) and not Recipe(">=", 2).accepts(1)
    assert Recipe("<=", 2).accepts(1) and not Recipe("<=", 2).accepts(3)
    assert SoupSpec(Recipe("==", 3), Recipe("==", 3)).read(("(at robot c11)",
                                                            "(delivered o2)")) == 2
    with pytest.raises(ValueError):
        Recipe("<", 2)


def test_main_simulate_from_files_and_loaded_templates(tmp_path: Path) -> None:
    import io

    rf = G.write(G.fork_doc(), tmp_path / "t.robot.json")
    hf = G.write(G.fork_human_doc(False), tmp_path / "t.human.json")
    buf = io.StringIO()
    assert main_simulate(rf, hf, alpha=0.0, seed=1, max_moves=12, stream=buf) == 0
    text = buf.getvalue()
    assert text.count("\n") > 12 and "robot: \"please do not smash c11\"" in text
    # The same run on loaded templates: the same trace.
    buf2 = io.StringIO()
    main_simulate(load_templates(rf), load_templates(hf), alpha=0.0, seed=1, max_moves=12,
                  stream=buf2)
    assert buf2.getvalue() == text
    buf3 = io.StringIO()
    main_simulate(rf, alpha=0.0, seed=1, max_moves=12, stream=buf3)
    assert buf3.getvalue().startswith("# no human templates: the human acts uniformly at random")


# ---------------------------------------------------------------- experiment
def test_experiment_writes_csv_and_figures(tmp_path: Path) -> None:
    robot_doc, human_doc = G.kitchen_docs()
    rf = G.write(robot_doc, tmp_path / "k.robot.json")
    hf = G.write(human_doc, tmp_path / "k.human.json")
    scen = Scenario("kitchen", "-", "-", "-", soup=SoupSpec(Recipe("==", 3), Recipe("==", 2)))
    out = tmp_path / "out"
    res = main_experiment("toy", out, files={"kitchen": (rf, hf)}, table={"toy": (scen,)},
                          alphas=(0.0, 0.1), runs=3, max_moves=60, soups=10, workers=2,
                          stride=2, log=open(tmp_path / "log.txt", "w"))  # noqa: SIM115
    with open(res.files["runs"], newline="") as fh:
        rows = list(csv.DictReader(fh))
    # 3 runs x (2 alphas adaptive + 2 alphas non-adaptive + 1 no-feedback)
    assert len(rows) == 15
    assert Counter(r["variant"] for r in rows) == {"adaptive": 6, "non-adaptive": 6,
                                                   "no-feedback": 3}
    for r in rows:
        assert r["soups"] == "10" and r["status"] == "stopped"
        assert float(r["robot_pct"]) + float(r["human_pct"]) == pytest.approx(100.0)
    # α = 0 with a fully compliant human: after at most one o2 soup the human
    # is asked for o3 for the rest of the run (window 100 > 10 soups).
    for r in rows:
        if r["variant"] == "adaptive" and float(r["alpha"]) == 0.0:
            assert float(r["robot_pct"]) >= 90.0
        if r["variant"] == "no-feedback":
            assert float(r["feedback_frequency"]) == 0.0
    for key in ("summary", "timeseries", "fig_kitchen", "summary_png"):
        assert res.files[key].exists()
    assert res.files["fig_kitchen"].read_bytes()[:4] == b"\x89PNG"
    with open(res.files["timeseries"], newline="") as fh:
        ts = list(csv.DictReader(fh))
    assert len(ts) == 5 * 30  # 5 (variant, alpha) groups x 60/2 samples
    # Determinism: the same experiment in one process gives the same runs.
    res2 = main_experiment("toy", tmp_path / "out2", files={"kitchen": (rf, hf)},
                           table={"toy": (scen,)}, alphas=(0.0, 0.1), runs=3, max_moves=60,
                           workers=1, stride=2, figures=False,
                           log=open(tmp_path / "log2.txt", "w"))  # noqa: SIM115
    assert res2.files["runs"].read_bytes() == res.files["runs"].read_bytes()


def test_experiment_needs_files_or_a_compiler(tmp_path: Path) -> None:
    with pytest.raises(HrliError, match="no compiled files"):
        main_experiment("overcooked", tmp_path, log=open(tmp_path / "l", "w"))  # noqa: SIM115
    with pytest.raises(HrliError, match="unknown experiment"):
        main_experiment("chess", tmp_path)
