"""Overcooked-AI layouts to PDDL (hrli.domains.overcooked_ai): reading, errors, bundled kitchens."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import hrli
from hrli.cli import main
from hrli.domains import overcooked_ai as oa
from hrli.errors import HrliError, SourceError, UnsupportedFeatureError

ROOT = Path(__file__).resolve().parents[1]
DOMAINS = ROOT / "domains"
GALLEY = ROOT / "tests" / "data" / "overcooked" / "galley.layout"


def test_bundled_directories_are_what_the_generator_writes(tmp_path: Path) -> None:
    for name in oa.CLASSIC:
        written = oa.write_bundled(name, tmp_path / name)
        for path in written:
            assert (DOMAINS / name / path.name).read_bytes() == path.read_bytes(), (name, path.name)


def test_bundled_grids_are_overcooked_ais_own() -> None:
    """The independent source: the layout files that the overcooked-ai package ships."""
    from overcooked_ai_py import utils  # the dev extra installs hrli[overcooked]
    # The package's counter_circuit.layout is a later tomato variant on another grid; the
    # counter circuit of the 2019 paper ships as counter_circuit_o_1order.layout.
    files = {name: name for name in oa.CLASSIC}
    files["counter_circuit"] = "counter_circuit_o_1order"
    for name, theirs in files.items():
        given = utils.read_layout_dict(theirs)
        rows = [row.strip() for row in given["grid"].split("\n")]
        ours = oa.bundled_layout(name)
        assert ours.grid == rows, name
        assert list(ours.orders) == sorted({len(o["ingredients"]) for o in
                                            given["start_all_orders"]}), name


def _facts(text: str, section: str) -> set[str]:
    """The atoms of a problem's ``(:init ...)`` or the ``name - type`` lines of ``(:objects``."""
    body = text[text.index(f"(:{section}") :]
    body = body[: body.index("(:goal") if section == "init" else body.index("(:init")]
    body = re.sub(r";[^\n]*", "", body)
    if section == "init":
        return {" ".join(m.split()) for m in re.findall(r"\(([^():]+)\)", body)}
    out = set()
    for names, kind in re.findall(r"([\w\s-]+?)\s+-\s+([\w-]+)", body.replace("(:objects", "")):
        out |= {f"{n} {kind}" for n in names.split()}
    return out


def test_generated_cramped_room_is_the_hand_written_model() -> None:
    ours = (DOMAINS / "cramped_room" / "problem.pddl").read_text()
    hand = (DOMAINS / "overcooked" / "problem.pddl").read_text()
    assert _facts(ours, "init") == _facts(hand, "init")
    assert _facts(ours, "objects") == _facts(hand, "objects")
    assert (DOMAINS / "cramped_room" / "domain.pddl").read_text() == (
        DOMAINS / "overcooked" / "domain.pddl").read_text()
    for scenario in oa.SCENARIOS:
        strip = [ln for ln in (DOMAINS / "overcooked" / f"task-{scenario}.ltl").read_text()
                 .splitlines() if ln and not ln.startswith("#")]
        mine = [ln for ln in (DOMAINS / "cramped_room" / f"task-{scenario}.ltl").read_text()
                .splitlines() if ln and not ln.startswith("#")]
        assert strip == mine, scenario


def test_generated_cramped_room_has_the_hand_written_state_count() -> None:
    """79,380 turn-based states: the count derived by hand in domains/overcooked/README.md."""
    d = DOMAINS / "cramped_room"
    result = hrli.compile(str(d / "domain.pddl"), str(d / "problem.pddl"),
                          str(d / "task-identical.ltl"))
    assert result.stats["states"] == 79_380
    assert result.stats["edges"] == 249_564


def test_counter_ranking_keeps_the_hand_written_counter_and_forced_handover() -> None:
    # cramped room: the bottom-middle counter, the hand-written model's choice
    assert oa.counter_ranking(oa.bundled_layout("cramped_room"))[0] == (2, 3)
    # forced coordination: a middle-column counter joins the two halves; the centre one first
    forced = oa.bundled_layout("forced_coordination")
    assert oa.counter_ranking(forced)[:3] == [(2, 2), (2, 1), (2, 3)]
    assert oa.model(forced).counters == ((2, 2),)


def test_the_automatic_abstraction_stays_within_the_budget() -> None:
    for name in oa.CLASSIC:
        m = oa.model(oa.bundled_layout(name))
        assert m.estimated_states() <= oa.STATE_BUDGET, name
        assert len(m.pots) >= 1
    # asymmetric advantages: the cooks' halves meet only at the two pots, so no counter is
    # needed for a handover and the counter goes before any pot: 2 turns x 7·7 placements x
    # 6² hands x 7² pots = 172,872 estimated states
    asym = oa.model(oa.bundled_layout("asymmetric_advantages"))
    assert asym.pots == ((4, 2), (4, 3)) and asym.counters == ()
    assert asym.estimated_states() == 172_872
    # counter circuit: 14 shared cells; even without a counter two pots estimate
    # 2 x 182 x 36 x 49 = 642,096 > 250,000, so one pot, the first in reading order
    circuit = oa.model(oa.bundled_layout("counter_circuit"))
    assert circuit.pots == ((3, 0),) and circuit.counters == ()
    assert oa.estimated_states(circuit.layout, 2, 0) == 642_096
    # more room, more kept: every pot and a counter of the coordination ring
    ring = oa.model(oa.bundled_layout("coordination_ring"), budget=10**7)
    assert len(ring.pots) == 2 and ring.counters == ((2, 2),)
    # explicit choices are kept as given
    m = oa.model(oa.bundled_layout("counter_circuit"), counters=0, pots=2)
    assert len(m.pots) == 2 and m.counters == ()


def test_position_pairs_of_separate_regions() -> None:
    # forced coordination: each cook in a region of three cells, so 3 x 3 placements
    assert oa.position_pairs(oa.bundled_layout("forced_coordination")) == 9
    # cramped room: six cells shared, 6 x 5 ordered placements
    assert oa.position_pairs(oa.bundled_layout("cramped_room")) == 30


def _layout(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "bad.layout"
    path.write_text(body)
    return path


GRID_OK = '''{
    "grid":  """XXPXX
                O  2O
                X1  X
                XDXSX""",
    "start_all_orders" : [{ "ingredients" : ["onion", "onion", "onion"]}]
}
'''


@pytest.mark.parametrize(
    ("old", "new", "line", "col", "words", "kind"),
    [
        # a tomato dispenser: the row "O  2T" is line 3, the T at column 21
        ("O  2O", "O  2T", 3, 21, ["tomato dispenser"], UnsupportedFeatureError),
        ("X1  X", "X1 3X", 4, 20, ["cook 3", "two cooks"], UnsupportedFeatureError),
        ("X1  X", "X1 ?X", 4, 20, ["unknown tile '?'"], SourceError),
        ("X1  X", "X1 X", 4, 20, ["row 2 has 4 tiles", "rectangle"], SourceError),
        ("X1  X", "X   X", 2, 17, ["no cook 1"], UnsupportedFeatureError),
        ("XDXSX", "XD SX", 5, 19, ["border"], SourceError),
        ('["onion", "onion", "onion"]', '["onion", "tomato"]', 6, 27, ["'tomato'", "onion soups"],
         UnsupportedFeatureError),
        ('"start_all_orders"', '"start_state"', 6, 5, ["start_state", "custom start state"],
         UnsupportedFeatureError),
        ("XDXSX\"\"\",", "XDXSX\"\"\" +,", 5, 27, ["not a Python literal"], SourceError),
    ],
)
def test_bad_layouts_name_file_line_and_column(
    tmp_path: Path, old: str, new: str, line: int, col: int, words: list[str], kind: type
) -> None:
    assert old in GRID_OK
    path = _layout(tmp_path, GRID_OK.replace(old, new))
    with pytest.raises(kind) as err:
        oa.read_layout(path)
    text = str(err.value)
    assert f"{path}:{line}:{col}:" in text, text
    for w in words:
        assert w in text, text


def test_the_good_layout_reads(tmp_path: Path) -> None:
    lay = oa.read_layout(_layout(tmp_path, GRID_OK))
    assert lay.starts == ((1, 2), (3, 1))
    assert lay.orders == (3,)
    assert lay.grid == ["XXPXX", "O  2O", "X1  X", "XDXSX"]


def test_a_pot_size_other_than_three_is_refused(tmp_path: Path) -> None:
    path = _layout(tmp_path, GRID_OK.replace('    "start_all', '    "num_items_for_soup": 2,\n'
                                             '    "start_all'))
    with pytest.raises(UnsupportedFeatureError, match="a pot of 2 ingredients"):
        oa.read_layout(path)


def test_unknown_bundled_name_suggests_one() -> None:
    with pytest.raises(HrliError, match="did you mean 'cramped_room'"):
        oa.layout_from("cramped_rom")


def test_cli_generate_a_new_layout_compiles_and_verifies(tmp_path: Path) -> None:
    """A layout the generator was not written for, in the same format, works the same way."""
    out = tmp_path / "galley"
    assert main(["overcooked", "generate", str(GALLEY), "-o", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "README.md", "domain.pddl", "problem.pddl",
        "task-compatible.ltl", "task-identical.ltl", "task-incompatible.ltl",
    ]
    target = tmp_path / "galley.json"
    assert main(["compile", str(out / "domain.pddl"), str(out / "problem.pddl"),
                 str(out / "task-compatible.ltl"), "-o", str(target)]) == 0
    assert main(["verify", str(target)]) == 0


def test_cli_generate_refuses_a_bad_layout_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = _layout(tmp_path, GRID_OK.replace("O  2O", "O  2T"))
    out = tmp_path / "out"
    assert main(["overcooked", "generate", str(bad), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:3:21:" in err and "Traceback" not in err
    assert not out.exists()


def test_bundled_names_reach_every_layout_and_task() -> None:
    for name in oa.CLASSIC:
        for scenario in oa.SCENARIOS:
            assert main(["compile", f"{name}:{scenario}", "--check"]) == 0


WIDE = '''{
    "grid": """XXXXXPXXXXXX
               O1        2S
               XXXXXDXXXXXX"""
}
'''


def _play_page(templates: Path) -> str:
    pytest.importorskip("starlette", reason="hrli play needs the play extra")
    pytest.importorskip("httpx", reason="Starlette's TestClient needs httpx")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from starlette.testclient import TestClient
    from hrli.runtime.play import build_session, create_app

    session = build_session(templates_json=str(templates), robot_delay=0.0)
    app = create_app(session, title="overcooked", allowed_hosts=["testserver"])
    return TestClient(app).get("/").text


def test_play_shows_a_generated_layout_in_the_kitchen_view(tmp_path: Path) -> None:
    target = tmp_path / "fc.json"
    assert main(["compile", "forced_coordination:identical", "-o", str(target)]) == 0
    html = _play_page(target)
    assert "overcooked view" in html
    assert html.count('<td class="tile') == 25  # the 5 x 5 grid
    for tile in ("pot30", "pot41", "onion01", "onion02", "dish03", "serve34", "counter22",
                 "c11", "c12", "c13", "c31", "c32", "c33"):
        assert f'data-tile="{tile}"' in html
    i = html.index('data-tile="c31"')  # cook 1, the robot, starts on (3, 1)
    assert 'title="robot"' in html[i : i + 400]


def test_play_shows_a_kitchen_wider_than_ten_tiles(tmp_path: Path) -> None:
    layout = _layout(tmp_path, WIDE)
    out = tmp_path / "wide"
    assert main(["overcooked", "generate", str(layout), "-o", str(out)]) == 0
    problem = (out / "problem.pddl").read_text()
    assert "c1_1" in problem and "pot5_0" in problem and "serve11_1" in problem
    target = tmp_path / "wide.json"
    assert main(["compile", str(out / "domain.pddl"), str(out / "problem.pddl"),
                 str(out / "task-identical.ltl"), "-o", str(target)]) == 0
    html = _play_page(target)
    assert html.count('<td class="tile') == 12 * 3
    j = html.index('data-tile="c10_1"')  # cook 2, the human, starts on (10, 1)
    assert 'title="human"' in html[j : j + 400]
