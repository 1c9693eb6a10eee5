"""``hrli replay``: a log is certified only if every field it reports is recomputed and agrees.

Regression tests for forged logs that used to "replay faithfully": a log edited
to claim the robot's goal 211 times (the original: 3), and edits of
``human_goal``, ``complied``, ``atoms``, ``state``, ``tier``, ``unsafe``,
``mover`` and ``step``; and for a header naming ``/dev/zero`` as its templates
file, which made replay read until it was killed.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

import pytest
import runtime_games as G

from hrli.cli import main
from hrli.errors import HrliError
from hrli.runtime.replay import replay
from hrli.runtime.simulate import simulate


@pytest.fixture()
def logged(tmp_path: Path) -> tuple[Path, list[dict[str, Any]]]:
    """A simulated run on the fork game, logged with atoms; its lines parsed."""
    robot = G.write(G.fork_doc(), tmp_path / "fork.robot.json")
    human = G.write(G.fork_human_doc(compliant=False), tmp_path / "fork.human.json")
    log = tmp_path / "logs" / "run.jsonl"
    simulate(robot, human, alpha=0.0, seed=4, max_moves=80, log=log, log_atoms=True)
    lines = [json.loads(x) for x in log.read_text().splitlines()]
    return log, lines


def _forge(log: Path, lines: list[dict[str, Any]], name: str) -> str:
    out = log.parent / name
    out.write_text("".join(json.dumps(x) + "\n" for x in lines))
    return str(out)


def test_the_original_replays_faithfully(logged: tuple[Path, list[dict[str, Any]]]) -> None:
    log, lines = logged
    report = replay(str(log))
    assert report.ok, report.mismatches
    goals = sum(1 for x in lines[1:] if x["robot_goal"])
    assert report.summary()["robot_goals"] == goals
    assert report.summary()["human_moves"] == 40


def test_a_claimed_goal_count_is_recomputed(logged: tuple[Path, list[dict[str, Any]]]) -> None:
    log, lines = logged
    truth = sum(1 for x in lines[1:] if x["robot_goal"])
    for x in lines[1:]:
        x["robot_goal"] = True  # claim the robot's goal at every move
    forged = _forge(log, lines, "forged.jsonl")
    report = replay(forged)
    assert not report.ok
    assert sum("`robot_goal`" in m for m in report.mismatches) == 80 - truth
    # The summary reports what happened, not what the log claims.
    assert report.summary()["robot_goals"] == truth
    assert main(["replay", forged]) == 1


@pytest.mark.parametrize(
    ("field", "pick", "value"),
    [
        ("human_goal", lambda x: True, lambda x: not x["human_goal"]),
        ("complied", lambda x: x["complied"] is not None, lambda x: not x["complied"]),
        ("atoms", lambda x: True, lambda x: ["(forged)"]),
        ("state", lambda x: True, lambda x: 99),
        ("next_state", lambda x: True, lambda x: 99),
        ("tier", lambda x: x["mover"] == "robot", lambda x: 4),
        ("unsafe", lambda x: x["mover"] == "human", lambda x: []),
        ("feedback", lambda x: x["mover"] == "human", lambda x: ["please smile"]),
        ("violations", lambda x: x["mover"] == "human", lambda x: []),
        ("frequency", lambda x: x["mover"] == "human", lambda x: 0.5),
        ("soup", lambda x: True, lambda x: 3),
        ("vertex", lambda x: True, lambda x: 42),
        ("step", lambda x: True, lambda x: 1000),
    ],
)
def test_every_field_is_checked(
    logged: tuple[Path, list[dict[str, Any]]], field: str, pick: Any, value: Any
) -> None:
    log, lines = logged
    target = next(x for x in lines[1:] if pick(x) and (field != "unsafe" or x["unsafe"]))
    target[field] = value(target)
    report = replay(_forge(log, lines, f"forged-{field}.jsonl"))
    assert any(f"`{field}`" in m for m in report.mismatches), report.mismatches


def test_a_forged_mover_or_a_dropped_move_stops_the_replay(
    logged: tuple[Path, list[dict[str, Any]]],
) -> None:
    log, lines = logged
    dropped = lines[:5] + lines[6:]
    report = replay(_forge(log, dropped, "dropped.jsonl"))
    assert not report.ok and len(report.events) == 4
    lines[3]["mover"] = "robot" if lines[3]["mover"] == "human" else "human"
    report = replay(_forge(log, lines, "mover.jsonl"))
    assert not report.ok and "turn" in report.mismatches[0]


def test_header_options_are_validated(logged: tuple[Path, list[dict[str, Any]]]) -> None:
    log, lines = logged
    for key, bad in (("alpha", 7), ("window", 0), ("live_rule", "lenient"), ("seed", [1])):
        forged = [dict(lines[0], **{key: bad})] + lines[1:]
        with pytest.raises(HrliError, match=f"`{key}`"):
            replay(_forge(log, forged, f"header-{key}.jsonl"))


def test_templates_missing_changed_or_special(
    logged: tuple[Path, list[dict[str, Any]]], tmp_path: Path
) -> None:
    log, lines = logged
    stored = log.parent / lines[0]["robot_file"]
    # Moved away: replay says where it looked.
    moved = tmp_path / "elsewhere.json"
    shutil.move(stored, moved)
    with pytest.raises(HrliError, match="cannot find the robot's templates file"):
        replay(str(log))
    # Given explicitly, the hash still has to match.
    assert replay(str(log), str(moved)).ok
    doc = json.loads(moved.read_text())
    doc["stats"] = {"edited": True}
    moved.write_text(json.dumps(doc))
    with pytest.raises(HrliError, match="sha256"):
        replay(str(log), str(moved))
    # A header naming a device or a FIFO is refused, never read.
    for special in ("/dev/zero", str(tmp_path / "fifo")):
        if special.endswith("fifo"):
            os.mkfifo(special)
        forged = [dict(lines[0], robot_file=special, robot_sha256=None)] + lines[1:]
        path = tmp_path / "special.jsonl"
        path.write_text("".join(json.dumps(x) + "\n" for x in forged))
        with pytest.raises(HrliError, match="not a regular file"):
            replay(str(path))


def test_a_log_that_is_a_device_is_refused() -> None:
    with pytest.raises(HrliError, match="not a regular file"):
        replay("/dev/zero")


def test_simulate_cli_log_replays_after_its_temporary_templates_are_gone(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    root = Path(__file__).resolve().parents[1] / "domains" / "gridworld"
    log = tmp_path / "grid.jsonl"
    files = [str(root / n) for n in ("domain.pddl", "problem.pddl", "task.ltl")]
    assert main(["simulate", *files, "--max-moves", "40", "--seed", "2", "--log", str(log)]) == 0
    capsys.readouterr()
    assert main(["replay", str(log)]) == 0
    assert "replays faithfully" in capsys.readouterr().out
