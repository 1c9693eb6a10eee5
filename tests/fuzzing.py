"""Seeded mutation fuzzing of every input format, through the ``hrli`` command line.

Each case takes one seed file (a PDDL domain or problem, a task file, a
pgsolver game, a HOA game, a templates file, a session log), applies one to
three seeded mutations (token deletion and duplication, truncation, keyword
swaps, non-ASCII and NUL bytes, deep nesting, huge numbers and names) and runs
the command that reads it.  Every case must:

* exit with a documented code (0, 1 or 2; 3 is an internal error, a bug);
* print no traceback;
* name a position in every user error (``file:line:column``, ``file:line``,
  or for JSON files the file and the key);
* finish within :data:`CASE_SECONDS` and keep the worker's peak memory under
  :data:`PEAK_RSS_MB` (the worker also runs under an address-space limit, so
  a runaway allocation fails fast and is reported).

Cases run in-process, many per worker process (so a case costs its own work,
not an interpreter start); a case that hangs or crashes its worker is caught
by the parent, which restarts the worker after it.  A failing input is saved
under ``tests/data/fuzz/`` (as oink keeps failing games): the file name says
how to run it, and ``tests/test_fuzz.py`` runs every saved file again as a
regression test.

``python tests/fuzzing.py --cases N [--seed S]`` is ``make fuzz N=…``.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import json
import os
import queue
import random
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
GRID = ROOT / "domains" / "gridworld"
SAVED = ROOT / "tests" / "data" / "fuzz"

#: Exit codes a case may end with (README: 0 ok, 1 negative answer, 2 user error).
DOCUMENTED_EXITS = (0, 1, 2)
#: Wall-clock bound of one case (the slowest seeds compile in about 2 s).
CASE_SECONDS = 30.0
#: Peak resident memory of a worker (its cases' inputs are a few KB to 200 KB).
PEAK_RSS_MB = 1500
#: Address-space limit of a worker: a runaway allocation fails, it is not swapped.
WORKER_AS_BYTES = 6 << 30

KINDS = ("domain", "problem", "task", "pg", "hoa", "templates", "log")

_TOKEN = re.compile(r"\s+|[()\[\]{},;:]|[^\s()\[\]{},;:]+")
_POSITION = re.compile(r"[^\s:]+:\d+(?::\d+)?")

KEYWORDS = {
    "pddl": [
        "define", "domain", "problem", ":requirements", ":types", ":predicates", ":action",
        ":parameters", ":precondition", ":effect", ":objects", ":init", ":goal", "and", "or",
        "not", "forall", "exists", "when", "imply", "=", "either", ":strips", ":typing",
        ":derived", ":constants", "-", "object", "?c", "?x", "cell", "increase",
    ],
    "task": [
        "players", "robot:", "human:", "first", "define", ":=", "forall", "exists", "count",
        "in", "G", "F", "X", "U", "R", "W", "&", "|", "->", "<->", "!", "true", "false",
        "human", "robot", ">=", "=", "cell", "blue", "red",
    ],
    "game": ["parity", "start", ";", ",", "0", "1", "2", "-1", '"name"'],
    "hoa": [
        "HOA:", "States:", "Start:", "AP:", "Acceptance:", "acc-name:", "--BODY--", "--END--",
        "State:", "spot-state-player:", "Inf(0)", "Fin(1)", "t", "f", "&", "|", "[t]", "{0}",
        "controllable-AP:", "properties:", "implicit-labels", "--ABORT--",
    ],
    "json": [
        "null", "true", "false", "0", "-1", "1e309", '"robot"', '"human"', "[]", "{}",
        '"hrli-templates"', '"step"', '"run"', "NaN", "Infinity", "99999999999999999999",
    ],
}
_FAMILY = {"domain": "pddl", "problem": "pddl", "task": "task", "pg": "game", "hoa": "hoa",
           "templates": "json", "log": "json"}
_NESTERS = {
    "pddl": ("(and ", ")"), "task": ("!(", ")"), "game": ("", ""), "hoa": ("(", ")"),
    "json": ("[", "]"),
}
_STRANGE = ["é", "²", "①", "\u202e", "\ufeff", "💥", "\x00", "\u2028", "\r", "\t", "ß", "İ"]


# -- seeds ------------------------------------------------------------------------------


def _tiny_game() -> str:
    # A hand-made game: 0 (robot) → 1, 2; 1 (human) → 0, 3; 2 → 2; 3 → 3, 0.
    return (
        "parity 3;\n"
        "0 2 0 1,2 \"start\";\n"
        "1 1 1 0,3;\n"
        "2 1 0 2;\n"
        "3 4 1 3,0;\n"
    )


def build_seeds(directory: Path) -> dict[str, bytes]:
    """The seed file of every kind, derived from the bundled gridworld and a tiny game."""
    from hrli.cli import main
    from hrli.compiler.export import game_to_hoa
    from hrli.solver.pgsolver import parse_pgsolver

    seeds = {
        "domain": (GRID / "domain.pddl").read_bytes(),
        "problem": (GRID / "problem.pddl").read_bytes(),
        "task": (GRID / "task.ltl").read_bytes(),
        "pg": _tiny_game().encode(),
        "hoa": game_to_hoa(parse_pgsolver(_tiny_game(), "tiny.pg")).encode(),
    }
    pg = directory / "tiny.pg"
    pg.write_bytes(seeds["pg"])
    templates = directory / "tiny.templates.json"
    log = directory / "run.jsonl"
    with _quiet():
        main(["solve", str(pg), "-o", str(templates), "--no-timings"])
        main(["simulate", str(GRID / "domain.pddl"), str(GRID / "problem.pddl"),
              str(GRID / "task.ltl"), "--max-moves", "12", "--log", str(log)])
    seeds["templates"] = templates.read_bytes()
    seeds["log"] = log.read_bytes()
    return seeds


@contextlib.contextmanager
def _quiet() -> Iterator[tuple[io.StringIO, io.StringIO]]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        yield out, err


# -- mutations --------------------------------------------------------------------------


def _tokens(text: str) -> list[str]:
    return _TOKEN.findall(text)


def _solid(tokens: list[str]) -> list[int]:
    return [i for i, t in enumerate(tokens) if t.strip()]


def mutate(data: bytes, kind: str, rng: random.Random) -> tuple[bytes, list[str]]:
    """Apply one to three seeded mutations; returns the bytes and what was done."""
    family = _FAMILY[kind]
    text = data.decode("utf-8")
    done: list[str] = []
    raw_bytes: list[tuple[int, bytes]] = []
    for _ in range(rng.choice((1, 1, 2, 3))):
        tokens = _tokens(text)
        solid = _solid(tokens) or [0]
        i = rng.choice(solid) if tokens else 0
        op = rng.choice(
            ("delete", "delete", "duplicate", "truncate", "keyword", "keyword", "strange",
             "nul", "nest", "number", "name", "swap", "bad-utf8", "repeat-line")
        )
        if not tokens:
            op = "strange"
        if op == "delete":
            del tokens[i]
        elif op == "duplicate":
            tokens.insert(i, tokens[i])
        elif op == "truncate":
            joined = "".join(tokens)
            text = joined[: rng.randrange(len(joined) + 1)]
            done.append(op)
            continue
        elif op == "keyword":
            tokens[i] = rng.choice(KEYWORDS[family])
        elif op == "strange":
            tokens.insert(i, rng.choice(_STRANGE))
        elif op == "nul":
            tokens.insert(i, "\x00")
        elif op == "nest":
            depth = rng.choice((60, 600, 3000, 20000))
            left, right = _NESTERS[family]
            tokens[i] = left * depth + tokens[i] + right * depth
            op = f"nest{depth}"
        elif op == "number":
            digits = rng.choice((19, 20, 40, 400, 5000))
            numbers = [j for j in solid if tokens[j].lstrip("-").isdigit()] or [i]
            j = rng.choice(numbers)
            tokens[j] = rng.choice("123456789") + "".join(
                rng.choice("0123456789") for _ in range(digits - 1)
            )
            op = f"number{digits}"
        elif op == "name":
            length = rng.choice((300, 5000, 100_000))
            words = [j for j in solid if tokens[j][:1].isalpha()] or [i]
            j = rng.choice(words)
            tokens[j] = tokens[j] + "x" * length
            op = f"name{length}"
        elif op == "swap" and len(solid) > 1:
            a, b = rng.sample(solid, 2)
            tokens[a], tokens[b] = tokens[b], tokens[a]
        elif op == "repeat-line":
            lines = "".join(tokens).splitlines(keepends=True)
            if lines:
                k = rng.randrange(len(lines))
                lines.insert(k, lines[k] * rng.choice((2, 50)))
            text = "".join(lines)
            done.append(op)
            continue
        elif op == "bad-utf8":
            raw_bytes.append((len("".join(tokens[:i]).encode()), rng.choice(
                (b"\xff", b"\xc3", b"\xe9", b"\xed\xa0\x80", b"\xfe\xff"))))
        text = "".join(tokens)
        done.append(op)
    out = text.encode("utf-8")
    for offset, junk in raw_bytes:
        offset = min(offset, len(out))
        out = out[:offset] + junk + out[offset:]
    return out, done


# -- cases ------------------------------------------------------------------------------


@dataclass
class Case:
    """One fuzz case: a mutated file of ``kind`` run through ``command``."""

    number: int
    kind: str
    path: str
    mutations: list[str]
    full: bool  # PDDL and task files: a full compile, else --check (no Spot, faster)


def argv_for(kind: str, path: str, workdir: str, full: bool) -> list[str]:
    """The command line that reads a ``kind`` file at ``path``."""
    domain, problem, task = str(GRID / "domain.pddl"), str(GRID / "problem.pddl"), str(
        GRID / "task.ltl"
    )
    if kind in ("domain", "problem", "task"):
        files = {"domain": domain, "problem": problem, "task": task}
        files[kind] = path
        argv = ["compile", files["domain"], files["problem"], files["task"]]
        if full:
            return [*argv, "-o", os.path.join(workdir, "out.json"), "--no-timings", "-q",
                    "--max-states", "20000", "--ltl-timeout", "10"]
        return [*argv, "--check"]
    if kind in ("pg", "hoa"):
        return ["solve", path, "-o", os.path.join(workdir, "out.json"), "--no-timings"]
    if kind == "templates":
        return ["verify", path]
    return ["replay", path]


def make_cases(seeds: dict[str, bytes], count: int, seed: int, directory: Path) -> list[Case]:
    rng = random.Random(seed)
    cases = []
    for number in range(count):
        kind = KINDS[number % len(KINDS)]
        data, done = mutate(seeds[kind], kind, rng)
        suffix = {"domain": ".pddl", "problem": ".pddl", "task": ".ltl", "pg": ".pg",
                  "hoa": ".hoa", "templates": ".json", "log": ".jsonl"}[kind]
        path = directory / f"case{number:05d}-{kind}{suffix}"
        path.write_bytes(data)
        cases.append(Case(number, kind, str(path), done, full=rng.random() < 0.15))
    return cases


# -- checking one outcome ---------------------------------------------------------------


def problems_of(code: int | None, err: str, seconds: float, rss_mb: float) -> list[str]:
    """Why an outcome breaks the rules of the module docstring (empty: it passes)."""
    found = []
    if code not in DOCUMENTED_EXITS:
        found.append(f"exit code {code} is not one of {DOCUMENTED_EXITS}")
    if "Traceback" in err:
        found.append("a traceback was printed")
    if "internal error" in err:
        found.append("an internal error was reported")
    if "out of memory" in err:
        found.append("ran out of memory")
    if code == 2 and not _POSITION.search(err) and not _names_a_json_key(err):
        found.append("a user error without a position")
    if seconds > CASE_SECONDS:
        found.append(f"took {seconds:.1f} s (bound {CASE_SECONDS:g} s)")
    if rss_mb > PEAK_RSS_MB:
        found.append(f"peak memory {rss_mb:.0f} MB (bound {PEAK_RSS_MB} MB)")
    return found


def _names_a_json_key(err: str) -> bool:
    # Templates-file errors name the file and the key: "t.json: vertices.priority[3]: …";
    # a log's header errors name the key of its one header line: "log header: `seed` …".
    return bool(re.search(r"\.jsonl?: [A-Za-z_`][\w.\[\]`]*|log header: `\w+`", err))


# -- the worker (runs cases in-process) ---------------------------------------------------


def run_one(argv: list[str]) -> tuple[int | None, str, float]:
    """Run ``hrli ARGV`` in this process; ``(exit code, stderr, seconds)``."""
    from hrli.cli import main

    start = time.perf_counter()
    code: int | None
    with _quiet() as (_, err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code if isinstance(exc.code, int) else 2
        except BaseException as exc:  # noqa: BLE001 - anything escaping main() is a failure
            import traceback

            err.write("Traceback (escaped main): " + "".join(traceback.format_exception(exc)))
            code = None
    return code, err.getvalue(), time.perf_counter() - start


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def worker(manifest: str, first: int) -> None:
    """Run the cases of ``manifest`` from index ``first``; one JSON line per case."""
    try:
        resource.setrlimit(resource.RLIMIT_AS, (WORKER_AS_BYTES, WORKER_AS_BYTES))
    except (ValueError, OSError):
        pass
    cases = json.loads(Path(manifest).read_text())
    for entry in cases[first:]:
        workdir = tempfile.mkdtemp(prefix="hrli-fuzz-")
        try:
            argv = argv_for(entry["kind"], entry["path"], workdir, entry["full"])
            print(json.dumps({"start": entry["number"]}), flush=True)
            code, err, seconds = run_one(argv)
        finally:
            shutil.rmtree(workdir, ignore_errors=True)
        kept = err if len(err) < 8000 else err[:4000] + err[-4000:]
        print(json.dumps({"number": entry["number"], "code": code, "err": kept,
                          "seconds": seconds, "rss_mb": _peak_rss_mb()}), flush=True)


@dataclass
class Outcome:
    case: Case
    code: int | None
    err: str
    seconds: float
    rss_mb: float
    problems: list[str]


def run_cases(cases: list[Case], log: Callable[[str], None] = lambda s: None) -> list[Outcome]:
    """Run ``cases`` in worker processes; restart a worker after a case that kills it."""
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as handle:
        json.dump([asdict(c) for c in cases], handle)
        manifest = handle.name
    outcomes: dict[int, Outcome] = {}
    by_number = {c.number: c for c in cases}
    order = [c.number for c in cases]
    position = 0
    try:
        while position < len(order):
            proc = subprocess.Popen(
                [sys.executable, __file__, "--worker", manifest, str(position)],
                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, cwd=ROOT,
            )
            lines: queue.Queue[str | None] = queue.Queue()

            def pump(stream: Any = proc.stdout, sink: queue.Queue[str | None] = lines) -> None:
                for line in stream:
                    sink.put(line)
                sink.put(None)

            threading.Thread(target=pump, daemon=True).start()
            current: int | None = None
            started = time.monotonic()
            while True:
                try:
                    line = lines.get(timeout=CASE_SECONDS + 15)
                except queue.Empty:
                    line = "timeout"
                if line is None or line == "timeout":
                    proc.kill()
                    proc.wait()
                    if current is not None:
                        case = by_number[current]
                        what = ("did not finish" if line == "timeout" else
                                f"killed its worker (exit {proc.returncode})")
                        outcomes[current] = Outcome(case, None, "", time.monotonic() - started,
                                                    0.0, [what])
                        log(f"case {current} ({case.kind}): {what}")
                        position = order.index(current) + 1
                    else:
                        position = len(order) if line is None else position
                    break
                msg = json.loads(line)
                if "start" in msg:
                    current, started = msg["start"], time.monotonic()
                    continue
                case = by_number[msg["number"]]
                found = problems_of(msg["code"], msg["err"], msg["seconds"], msg["rss_mb"])
                outcomes[case.number] = Outcome(case, msg["code"], msg["err"], msg["seconds"],
                                                msg["rss_mb"], found)
                current = None
                position = order.index(case.number) + 1
                if found:
                    tail = msg["err"].strip().splitlines()[-3:]
                    log(f"case {case.number} ({case.kind}, {case.mutations}): {found}")
                    for line in tail:
                        log(f"    | {line[:300]}")
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    finally:
        os.unlink(manifest)
    return [outcomes[n] for n in order if n in outcomes]


def save_failure(outcome: Outcome) -> Path:
    """Keep a failing input under tests/data/fuzz/ (its name says how to run it)."""
    SAVED.mkdir(parents=True, exist_ok=True)
    data = Path(outcome.case.path).read_bytes()
    digest = hashlib.sha256(data).hexdigest()[:12]
    mode = "full" if outcome.case.full else "check"
    suffix = Path(outcome.case.path).suffix
    target = SAVED / f"{outcome.case.kind}-{mode}-{digest}{suffix}"
    target.write_bytes(data)
    if outcome.case.kind == "log":
        # Replay looks for the templates files the log names beside it.
        for templates in Path(outcome.case.path).parent.glob("templates-*.json"):
            shutil.copy(templates, SAVED / templates.name)
    return target


def saved_case(path: Path, number: int) -> Case:
    """A :class:`Case` for a file saved by :func:`save_failure`."""
    kind, mode = path.name.split("-")[:2]
    return Case(number, kind, str(path), ["saved"], full=mode == "full")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--no-save", action="store_true", help="do not keep failing inputs")
    parser.add_argument("--worker", nargs=2, metavar=("MANIFEST", "FIRST"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        worker(args.worker[0], int(args.worker[1]))
        return 0
    with tempfile.TemporaryDirectory(prefix="hrli-fuzz-") as tmp:
        directory = Path(tmp)
        seeds = build_seeds(directory)
        cases = make_cases(seeds, args.cases, args.seed, directory)
        start = time.monotonic()
        outcomes = run_cases(cases, log=lambda s: print(s, file=sys.stderr, flush=True))
        failed = [o for o in outcomes if o.problems]
        codes: dict[str, int] = {}
        for o in outcomes:
            codes[str(o.code)] = codes.get(str(o.code), 0) + 1
        slowest = max((o.seconds for o in outcomes), default=0.0)
        peak = max((o.rss_mb for o in outcomes), default=0.0)
        print(
            f"fuzz: {len(outcomes)} cases (seed {args.seed}) in {time.monotonic() - start:.0f} s; "
            f"exit codes {dict(sorted(codes.items()))}; slowest case {slowest:.1f} s; "
            f"peak worker memory {peak:.0f} MB; {len(failed)} failed"
        )
        if failed and not args.no_save:
            for o in failed:
                print(f"  saved {save_failure(o)}: {o.problems}")
    return 1 if failed or len(outcomes) < len(cases) else 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
