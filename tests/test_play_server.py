"""``hrli play`` through Starlette's TestClient: pages, moves, the robot, bad requests, logs.

The game is a hand-written templates file (docs/format.md) of a small
gridworld, built by :func:`tiny_grid_document`: a 3×3 grid, the human places
and removes red blocks (at most two), the robot blue ones (at most one).
Its templates are written by hand from rules stated below, not computed by
the solver, so every expected value in these tests follows from the rules:

* Π_h: ``place-red c22`` is unsafe; every ``remove-red`` is co-live; one
  unconditional live group: every ``place-red c13`` edge;
* Π_r: every ``remove-blue`` is co-live; one unconditional live group: every
  ``place-blue c22`` edge;
* the robot's task "G F blue c22": priority 2 where ``(blue c22)`` holds, else 1
  (the human's file: "G F red c13").
"""

from __future__ import annotations

import itertools
import json
import os
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("starlette", reason="hrli play needs starlette (pip install starlette)")
pytest.importorskip("httpx", reason="Starlette's TestClient needs httpx")

with warnings.catch_warnings():
    # Starlette 1.x suggests httpx2 for its TestClient; httpx works and is what we have.
    warnings.simplefilter("ignore")
    from starlette.testclient import TestClient

from hrli.runtime.play import build_session, create_app  # noqa: E402
from hrli.runtime.replay import main_replay, read_log, replay  # noqa: E402

CELLS = [f"c{r}{c}" for r in (1, 2, 3) for c in (1, 2, 3)]
MAX_RED, MAX_BLUE = 2, 1


def tiny_grid_document(objective: str = "robot") -> dict[str, Any]:
    """The templates file of the module docstring (``objective`` robot or human)."""
    states: list[tuple[frozenset[str], frozenset[str], int]] = []
    for k in range(MAX_RED + 1):
        for reds in itertools.combinations(CELLS, k):
            free = [c for c in CELLS if c not in reds]
            blue_options: list[list[str]] = [[]] + [[c] for c in free]
            for blues in blue_options:
                for turn in (1, 0):  # human first, as in the paper's Fig. 2
                    states.append((frozenset(reds), frozenset(blues), turn))
    index = {s: i for i, s in enumerate(states)}

    def atoms(s: tuple[frozenset[str], frozenset[str], int]) -> list[str]:
        return sorted([f"(red {c})" for c in s[0]] + [f"(blue {c})" for c in s[1]])

    src: list[int] = []
    tgt: list[int] = []
    act: list[str] = []
    for i, (red, blue, owner) in enumerate(states):
        mine, other = (red, blue) if owner == 1 else (blue, red)
        colour, limit = ("red", MAX_RED) if owner == 1 else ("blue", MAX_BLUE)
        moves = []
        if len(mine) < limit:
            moves += [
                (f"(place-{colour} {c})", mine | {c}) for c in CELLS if c not in mine | other
            ]
        moves += [(f"(remove-{colour} {c})", mine - {c}) for c in sorted(mine)]
        for name, after in moves:
            nxt = (after, blue, 0) if owner == 1 else (red, after, 1)
            src.append(i)
            tgt.append(index[nxt])
            act.append(name)
    goal = "(blue c22)" if objective == "robot" else "(red c13)"
    label = [int("(blue c22)" in atoms(s)) | int("(red c13)" in atoms(s)) << 1 for s in states]
    priority = [2 if goal in atoms(s) else 1 for s in states]
    edges = range(len(src))

    def where(pred: Any) -> list[int]:
        return [e for e in edges if pred(act[e], states[src[e]][2])]

    human = {
        "unsafe": where(lambda a, o: a == "(place-red c22)"),
        "co_live": where(lambda a, o: a.startswith("(remove-red")),
        "live_groups": [{"condition": 0, "edges": where(lambda a, o: a == "(place-red c13)")}],
    }
    robot = {
        "unsafe": [],
        "co_live": where(lambda a, o: a.startswith("(remove-blue")),
        "live_groups": [{"condition": 0, "edges": where(lambda a, o: a == "(place-blue c22)")}],
    }
    everything = list(range(len(states)))
    cooperative = [i for i, s in enumerate(states) if "c22" not in s[0]]
    return {
        "format": "hrli-templates",
        "version": 1,
        "source": {"kind": "pddl", "domain": "tiny", "problem": "tiny", "task": "tiny"},
        "propositions": ["center", "corner"],
        "states": {
            "atoms": [atoms(s) for s in states],
            "owner": ["robot" if s[2] == 0 else "human" for s in states],
            "label": label,
        },
        "automaton": {
            "propositions": ["center" if objective == "robot" else "corner"],
            "states": 1,
            "initial": 0,
            "acceptance": "parity max even",
            "transitions": [
                {"source": 0, "target": 0, "priority": 1, "label": "!p", "valuations": [0]},
                {"source": 0, "target": 0, "priority": 2, "label": "p", "valuations": [1]},
            ],
        },
        "vertices": {
            "id": everything,
            "owner": [s[2] for s in states],
            "priority": priority,
            "state": everything,
            "automaton_state": [0] * len(states),
            "name": [None] * len(states),
        },
        "edges": {"source": src, "target": tgt, "action": act},
        "initial_vertex": index[(frozenset(), frozenset(), 1)],
        "objective": objective,
        "winning_regions": {"cooperative": cooperative, "zero_sum": []},
        "condition_sets": [everything],
        "templates": {"human": human, "robot": robot},
        "status": {"cooperative_win": True, "wins_alone": False},
        "stats": {"states": len(states), "vertices": len(states), "edges": len(src)},
    }


def write_tiny_grid(directory: Path) -> tuple[str, str]:
    """Both files of the tiny gridworld in ``directory``: (robot's, human's)."""
    paths = []
    for objective in ("robot", "human"):
        p = directory / f"tiny.{objective}.json"
        p.write_text(json.dumps(tiny_grid_document(objective), sort_keys=True), encoding="utf-8")
        paths.append(str(p))
    return paths[0], paths[1]


@pytest.fixture()
def game(tmp_path: Path) -> Iterator[dict[str, Any]]:
    robot_json, human_json = write_tiny_grid(tmp_path)
    logs = tmp_path / "logs"
    session = build_session(
        templates_json=robot_json, human_json=human_json,
        log_dir=str(logs), participant="p07", seed=11, alpha=0.05, robot_delay=0.0,
    )
    app = create_app(session, title="tiny", allowed_hosts=["testserver"])
    client = TestClient(app)
    yield {"client": client, "session": session, "token": app.state.play.token, "logs": logs}
    session.close()


def post(g: dict[str, Any], url: str, **fields: Any) -> Any:
    data = {"token": g["token"], **{k: str(v) for k, v in fields.items()}}
    return g["client"].post(url, data=data, headers={"X-Hrli-Fragment": "1"})


def state(g: dict[str, Any]) -> dict[str, Any]:
    return g["client"].get("/state").json()


def human(g: dict[str, Any], action: str) -> dict[str, Any]:
    s = state(g)
    r = post(g, "/act", step=s["step"], action=action)
    assert r.status_code == 200, r.text
    return state(g)


def robot(g: dict[str, Any]) -> dict[str, Any]:
    s = state(g)
    r = post(g, "/robot", step=s["step"])
    assert r.status_code == 200, r.text
    return state(g)


def test_page_renders_the_grid_and_the_unsafe_warning(game: dict[str, Any]) -> None:
    r = game["client"].get("/")
    assert r.status_code == 200
    html = r.text
    assert html.count("<td data-cell=") == 9  # the 3×3 grid of Fig. 2
    assert "gridworld view" in html
    assert "Your turn." in html
    # Unsafe edges are named at every human turn, before any violation.
    assert "please do not place-red c22" in html
    assert 'data-action="place-red c22"' in html and "b-unsafe" in html
    # No tunable feedback yet: nothing was violated.
    assert "please place-red c13" not in html
    assert r.headers["content-security-policy"].startswith("default-src 'self'")
    assert game["client"].get("/static/play.js").status_code == 200
    assert game["client"].get("/static/play.css").status_code == 200


def test_moves_advance_and_the_robot_answers_within_its_template(game: dict[str, Any]) -> None:
    s = human(game, "place-red c11")
    assert s["turn"] == "robot" and "(red c11)" in s["atoms"] and s["step"] == 1
    s = robot(game)
    # Π_r allows only place-blue here (remove-blue is co-live, and there is no blue yet).
    assert s["last_robot_action"].startswith("place-blue ")
    blue = s["last_robot_action"].split()[1]
    assert blue != "c11" and f"(blue {blue})" in s["atoms"]
    assert s["turn"] == "human" and s["step"] == 2
    # place-red c11 broke the active unconditional live group: 1 of 1 human moves.
    assert s["frequency"] == 1.0 and s["feedback_on"] is True
    if blue != "c13":
        assert "please place-red c13" in s["feedback"]
    html = game["client"].get("/").text
    assert "The robot: <b>place-blue" in html
    # Π_r at a vertex with one blue block: remove-blue is co-live, place-blue impossible
    # (one blue at most), so the robot falls back to a co-live edge: still a remove-blue.
    human(game, "remove-red c11")
    s = robot(game)
    assert s["last_robot_action"] == f"remove-blue {blue}"


def test_feedback_follows_alpha(game: dict[str, Any]) -> None:
    assert post(game, "/alpha", alpha="1").status_code == 200
    human(game, "place-red c11")
    s = robot(game)
    # frequency 1.0 is not > α = 1.0: only the unsafe warning (if c22 is free) is shown.
    assert s["feedback_on"] is False
    assert all(m.startswith("please do not place-red c22") for m in s["feedback"])
    assert post(game, "/alpha", alpha="0.5").status_code == 200
    human(game, "remove-red c11")  # co-live: 2 of 2 violating, 1.0 > 0.5
    s = robot(game)
    assert s["feedback_on"] is True and s["alpha"] == 0.5


def test_malformed_requests_are_400_without_traceback(game: dict[str, Any]) -> None:
    c, tok = game["client"], game["token"]
    bad = [
        c.post("/act", data={"token": tok, "step": "x", "action": "place-red c11"}),
        c.post("/act", data={"token": tok, "step": "0"}),
        c.post("/act", data={"step": "0", "action": "place-red c11"}),
        c.post("/act", data={"token": tok, "step": "0", "action": "fly-away"}),
        c.post("/act", data={"token": tok, "step": "0", "action": "place-blue c11"}),
        c.post("/act", data={"token": tok, "step": "0", "action": "a", "evil": "1"}),
        c.post("/act", content=b"token=a&token=b", headers={"content-type":
                                                              "application/x-www-form-urlencoded"}),
        c.post("/act", content=b"\xff\xfe", headers={"content-type":
                                                     "application/x-www-form-urlencoded"}),
        c.post("/act", content=b"<xml/>", headers={"content-type": "text/xml"}),
        c.post("/act", content=b"[1, 2]", headers={"content-type": "application/json"}),
        c.post("/act", content=b"{", headers={"content-type": "application/json"}),
        c.post("/act", content=b"action=" + b"a" * 5000,
               headers={"content-type": "application/x-www-form-urlencoded"}),
        c.post("/alpha", data={"token": tok, "alpha": "nan"}),
        c.post("/alpha", data={"token": tok, "alpha": "1.5"}),
        c.post("/alpha", data={"token": tok, "alpha": "-0"}),
        c.post("/restart", data={}),
    ]
    codes = [r.status_code for r in bad]
    # "-0" parses as 0.0, a valid α: every other request is malformed.
    assert codes == [400] * 14 + [200, 400], codes
    for r in bad:
        assert "Traceback" not in r.text and "File \"" not in r.text
    assert c.post("/act", data={"token": "nope", "step": "0", "action": "x"}).status_code == 403
    assert c.get("/act").status_code == 405
    assert c.get("/etc/passwd").status_code == 404
    assert c.get("/static/../session.py").status_code == 404
    assert c.get("/", headers={"host": "evil.example"}).status_code == 400
    # A JSON body is accepted as well.
    r = c.post("/act", json={"token": tok, "step": 0, "action": "(place-red c12)"},
               follow_redirects=False)
    assert r.status_code == 303 and state(game)["turn"] == "robot"
    # Stale or out-of-turn requests are conflicts, not errors, and change nothing.
    assert post(game, "/act", step=1, action="place-red c13").status_code == 409
    assert post(game, "/robot", step=0).status_code == 409
    assert state(game)["step"] == 1


def test_log_lines_and_replay(game: dict[str, Any], tmp_path: Path) -> None:
    plays = ["place-red c11", "remove-red c11", "place-red c13", "place-red c31"]
    for a in plays:
        available = [x["action"] for x in state(game)["actions"]]
        human(game, a if a in available else available[0])
        robot(game)
    n = state(game)["step"]
    game["session"].close()
    logs = sorted(p for p in game["logs"].iterdir() if p.suffix == ".jsonl")
    assert len(logs) == 1 and logs[0].name.startswith("p07-")
    lines = [json.loads(x) for x in logs[0].read_text(encoding="utf-8").splitlines()]
    head, steps = lines[0], lines[1:]
    assert head["kind"] == "run" and head["participant"] == "p07" and head["seed"] == 11
    assert len(steps) == n
    first = steps[0]
    assert first["mover"] == "human" and first["action"] == "(place-red c11)"
    assert first["state"] is not None and first["atoms"] == ["(red c11)"]
    assert first["feedback"] == ["please do not place-red c22"]  # the unsafe warning
    assert first["complied"] is True  # it did not place-red c22
    assert first["violations"] == [{"kind": "live_group", "edge": first["edge"], "group": 0}]
    assert first["time"].endswith("Z") and first["shown"] <= first["time"]
    assert all(x["mover"] == ("human" if i % 2 == 0 else "robot") for i, x in enumerate(steps))
    assert all(x["complied"] is None for x in steps if x["mover"] == "robot")
    # The templates were stored beside the log: the replay needs nothing else.
    header, events, extras = read_log(str(logs[0]))
    assert len(events) == n and set(extras[0]) == {"time", "shown"}
    report = replay(str(logs[0]))
    assert report.ok, report.mismatches
    assert report.summary()["human_moves"] == n // 2
    png = tmp_path / "session.png"
    with open(os.devnull, "w") as devnull:
        assert main_replay(str(logs[0]), plot=str(png), stream=devnull) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # A log whose robot move was edited no longer replays faithfully.
    robot_line = next(i for i, x in enumerate(lines) if x.get("mover") == "robot")
    blue = lines[robot_line]["action"]
    doc = tiny_grid_document()
    v = doc["vertices"]["id"].index(lines[robot_line]["vertex"])
    pairs = enumerate(zip(doc["edges"]["source"], doc["edges"]["action"], strict=True))
    other = next(e for e, (s_, a) in pairs if s_ == v and a != blue and a.startswith("(place-blue"))
    lines[robot_line]["action"] = doc["edges"]["action"][other]
    lines[robot_line]["edge"] = other
    lines[robot_line]["next_state"] = doc["edges"]["target"][other]
    forged = tmp_path / "logs" / "forged.jsonl"
    forged.write_text("".join(json.dumps(x) + "\n" for x in lines[: robot_line + 1]))
    bad = replay(str(forged))
    assert not bad.ok and "the robot with seed 11" in bad.mismatches[0]
    with open(os.devnull, "w") as devnull:
        assert main_replay(str(forged), stream=devnull) == 1


def test_restart_starts_a_new_game_and_log(game: dict[str, Any]) -> None:
    human(game, "place-red c11")
    r = post(game, "/restart")
    assert r.status_code == 200
    s = state(game)
    assert s["step"] == 0 and s["game"] == 2 and s["atoms"] == [] and s["turn"] == "human"
    assert len([p for p in game["logs"].iterdir() if p.suffix == ".jsonl"]) == 2


def test_plain_forms_redirect_and_robot_form_without_javascript(game: dict[str, Any]) -> None:
    c, tok = game["client"], game["token"]
    r = c.post("/act", data={"token": tok, "step": "0", "action": "place-red c11"},
               follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"] == "/"
    html = c.get("/").text
    assert 'data-turn="robot"' in html and "let the robot move" in html


def test_generic_and_kitchen_views_are_chosen_from_the_data(tmp_path: Path) -> None:
    from hrli.runtime.play.views import GenericView, GridView, KitchenView, detect_view
    from hrli.runtime.templates import load_templates

    t = load_templates(tiny_grid_document())
    assert isinstance(detect_view(t), GridView)
    # Rename the predicates: the same game is no longer a gridworld, so the generic view.
    doc = json.loads(json.dumps(tiny_grid_document()).replace("red c", "stone c"))
    assert isinstance(detect_view(load_templates(doc)), GenericView)
    # A two-cell kitchen in Overcooked's vocabulary (domains/overcooked/domain.pddl).
    kitchen_states = [
        ["(at human c11)", "(hand-empty human)", "(pot-empty pot21)", "(at robot c12)"],
        ["(at human c11)", "(holding human onion)", "(pot-empty pot21)", "(at robot c12)"],
    ]
    kitchen_actions = ["(pick-onion human c11 onion01)", "(move robot c12 c11)"]
    n = len(kitchen_states)
    kdoc = tiny_grid_document()
    kdoc["states"] = {"atoms": kitchen_states, "owner": ["human", "robot"], "label": [0, 0]}
    kdoc["automaton"] = None
    kdoc["vertices"] = {"id": [0, 1], "owner": [1, 0], "priority": [1, 1], "state": [0, 1],
                        "automaton_state": [None, None], "name": [None, None]}
    kdoc["edges"] = {"source": [0, 1], "target": [1, 0], "action": kitchen_actions}
    kdoc["initial_vertex"] = 0
    kdoc["winning_regions"] = {"cooperative": [0, 1], "zero_sum": []}
    kdoc["condition_sets"] = [[0, 1]]
    kdoc["templates"] = {p: {"unsafe": [], "co_live": [], "live_groups": []}
                         for p in ("human", "robot")}
    kt = load_templates(kdoc)
    view = detect_view(kt)
    assert isinstance(view, KitchenView) and n == 2
    assert view.cells == {"c11": (1, 1), "c12": (1, 2)}
    assert view.stations["onion01"].kind == "onion" and view.stations["onion01"].xy == (0, 1)
    facts = view.facts(kitchen_states[1])
    assert facts["holding"] == {"human": "onion"} and facts["station"]["pot21"] == "empty"


# ---------------------------------------------------------------- the real domains
def test_real_gridworld_robot_moves_are_template_allowed(
    compiled_gridworld: tuple[str, str],
) -> None:
    robot_json, human_json = compiled_gridworld
    raw = json.loads(Path(robot_json).read_text(encoding="utf-8"))
    pi_r = raw["templates"]["robot"]
    banned = set(pi_r["unsafe"]) | set(pi_r["co_live"])
    coop = set(raw["winning_regions"]["cooperative"])
    session = build_session(templates_json=robot_json, human_json=human_json,
                            seed=4, robot_delay=0.0)
    app = create_app(session, title="gridworld", allowed_hosts=["testserver"])
    g = {"client": TestClient(app), "token": app.state.play.token}
    html = g["client"].get("/").text
    assert html.count("<td data-cell=") == 9 and "gridworld view" in html
    # The first move of the paper's Fig. 2 (domain.pddl: place-red adds (red c)).
    s = human(g, "place-red c11")
    assert s["atoms"] == ["(red c11)"]
    import random

    rng = random.Random(1)
    for _ in range(20):
        s = robot(g)
        ev = session.events[-1]
        assert ev.mover == "robot"
        if ev.vertex in coop:  # Prop. 2 (iii): an allowed edge exists; the robot takes one
            assert ev.edge not in banned and ev.tier == 1
        assert raw["edges"]["action"][ev.edge] == f"({s['last_robot_action']})"
        s = human(g, rng.choice(s["actions"])["action"])
    assert state(g)["progress"]["moves"] == 41


def test_real_overcooked_kitchen_view(
    compile_domain: Callable[[str, str, str], tuple[str, str]],
) -> None:
    robot_json, _ = compile_domain("overcooked", "problem-small.pddl", "task-compatible.ltl")
    session = build_session(templates_json=robot_json, robot_delay=0.0)
    app = create_app(session, title="overcooked", allowed_hosts=["testserver"])
    client = TestClient(app)
    html = client.get("/").text
    assert "overcooked view" in html
    # problem-small.pddl: a 4×4 layout, pot10 top, onion20 top, dish02 left, serve32 right;
    # the robot starts on c12 and the human on c21.
    assert html.count('<td class="tile') == 16
    for tile in ("pot10", "onion20", "dish02", "serve32", "c11", "c21", "c12", "c22"):
        assert f'data-tile="{tile}"' in html
    i = html.index('data-tile="c12"')
    assert 'title="robot"' in html[i : i + 400]
    j = html.index('data-tile="c21"')
    assert 'title="human"' in html[j : j + 400]
    assert 'data-action="pick-onion human c21 onion20"' in html


def test_a_bare_parity_game_is_playable(tmp_path: Path) -> None:
    # Three vertices, human 0 -> {1, 2}, robot 1 -> 0, robot 2 -> 0 (docs/format.md, a
    # pgsolver game: no states, no automaton, null actions).  0 -> 2 is unsafe for the human.
    doc = {
        "format": "hrli-templates", "version": 1, "source": {"kind": "pgsolver", "game": "g"},
        "propositions": [], "states": None, "automaton": None,
        "vertices": {"id": [0, 1, 2], "owner": [1, 0, 0], "priority": [0, 2, 1],
                     "state": [None] * 3, "automaton_state": [None] * 3,
                     "name": ["start", "good", "bad"]},
        "edges": {"source": [0, 0, 1, 2], "target": [1, 2, 0, 0], "action": [None] * 4},
        "initial_vertex": 0, "objective": "robot",
        "winning_regions": {"cooperative": [0, 1], "zero_sum": []}, "condition_sets": [],
        "templates": {"human": {"unsafe": [1], "co_live": [], "live_groups": []},
                      "robot": {"unsafe": [], "co_live": [], "live_groups": []}},
        "status": {}, "stats": {},
    }
    path = tmp_path / "bare.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    session = build_session(templates_json=str(path), robot_delay=0.0)
    app = create_app(session, allowed_hosts=["testserver"])
    g = {"client": TestClient(app), "token": app.state.play.token}
    html = g["client"].get("/").text
    assert "generic view" in html and "vertex 0 (start)" in html
    assert "please do not move to vertex 2" in html
    s = human(g, "move to vertex 1")
    assert s["vertex"] == 1 and s["turn"] == "robot"
    s = robot(g)
    assert s["vertex"] == 0 and s["last_robot_action"] is None
    # A goal is a vertex of the top even priority (GoalSpec "accepting"): vertex 1, once.
    assert session.progress.robot_goals == 1


def test_replay_checks_simulation_logs_too(tmp_path: Path) -> None:
    # hrli simulate writes the same event format; its robot, human and monitor loop is a
    # separate implementation, so a faithful replay cross-checks the two.
    from hrli.runtime.simulate import simulate

    robot_json, human_json = write_tiny_grid(tmp_path)
    log = tmp_path / "sim.jsonl"
    simulate(robot_json, human_json, alpha=0.1, seed=4, max_moves=120, comply=0.5, log=str(log))
    report = replay(str(log))
    assert report.ok, report.mismatches
    assert report.summary()["moves"] == 120
