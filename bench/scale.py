"""Benchmark: the explicit engine at scale, beside a baseline commit measured in the same run.

For each case a fresh child process runs one command; the parent takes its
wall time and peak RSS (``os.wait4``).  Inside the ``hrli compile`` child each
stage of the driver's timer is wrapped: the kernel's peak-RSS counter is
reset when the stage starts (``/proc/self/clear_refs``, value 5) and read
when it ends (``VmHWM``), so every stage gets its own peak; "export" is what
follows the last timed stage (writing the templates).  The budget columns
divide a stage's peak above the process's resident size when the stage
started by the number of product vertices and edges.

Cases:

* ``gridN``: the N×N gridworld of ``bench/gridworld.py`` — ``hrli compile``
  (templates written as ``--format`` says; the baseline writes its JSON),
  then ``hrli verify`` and the runtime's loader on the file it wrote;
* ``rand700k``: a seeded random game (out-degree 2-4, priorities 0-7, like
  the corpus's ``rand_7000.pg``) — ``hrli solve`` against Spot's
  ``solve_game`` on the same pgsolver file, each as a whole command;
* ``gridworld`` / ``overcooked-*``: the bundled models of ``bench/compile.py``
  (median of ``--repeat`` compiles after a warm-up).

The baseline is a commit of this repository (``--baseline``, default the
last commit before the scale work), unpacked with ``git archive`` into a
temporary directory and imported through ``PYTHONPATH`` by the same
interpreter, so both sides run with the same numpy, Spot and machine.

    python bench/scale.py [--cases grid3,grid4,grid5,rand700k,gridworld] [--baseline REV]
                          [--format bin|json] [--no-baseline] [--repeat 3]
                          [--verify-baseline REV]

``--verify-baseline REV`` also runs REV's ``hrli verify`` on the file this tree
wrote (under the same ``--verify-memory`` cap), so the verifier's own change is
measured on the same file in the same run.  Mind the machine: the default
baseline writes the 5×5 grid's templates as JSON, which needs about 9.5 GB.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from gridworld import write_gridworld  # noqa: E402

#: The last commit of main before the memory/speed work (the numbers in the README).
BASELINE = "ae13297"

# A user's installation has its .pyc files.
GNU_TIME = "/usr/bin/time" if os.path.exists("/usr/bin/time") else None

ENV = {k: v for k, v in os.environ.items() if k not in ("PYTHONDONTWRITEBYTECODE", "PYTHONPATH")}

STAGES = ("parse", "automaton", "ground", "product", "solve", "export")

# Runs in the child: wraps the driver's stage timer to record each stage's own
# peak RSS, then runs the CLI with the given arguments.
_COMPILE_CHILD = r"""
import json, sys, time
from contextlib import contextmanager

def _status(key):
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key):
                return int(line.split()[1]) / 1024
    return 0.0

def _reset_peak():
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")

records = []
import hrli.driver as driver
_last = {"start_mb": _status("VmRSS"), "t": time.perf_counter()}

@contextmanager
def stage(self, name, *args, **kwargs):
    start_mb = _status("VmRSS")
    _reset_peak()
    t = time.perf_counter()
    try:
        yield
    finally:
        self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t
        records.append({"stage": name, "seconds": time.perf_counter() - t,
                        "start_mb": start_mb, "peak_mb": _status("VmHWM")})
        _last["start_mb"] = _status("VmRSS")
        _last["t"] = time.perf_counter()
        _reset_peak()

driver.Timer.stage = stage
from hrli.cli import main
code = 1
try:
    code = main(sys.argv[2:])
finally:
    records.append({"stage": "export", "seconds": time.perf_counter() - _last["t"],
                    "start_mb": _last["start_mb"], "peak_mb": _status("VmHWM")})
    with open(sys.argv[1], "w") as f:
        json.dump({"records": records, "code": code}, f)
sys.exit(code)
"""

_LOAD_CHILD = r"""
import sys, time
t = time.perf_counter()
from hrli.runtime.templates import load_templates
tpl = load_templates(sys.argv[1])
v = tpl.initial if hasattr(tpl, "initial") else 0
tpl.out_edges(int(v))
print(time.perf_counter() - t)
"""

_SPOT_CHILD = r"""
import sys
import spot
game = spot.automaton(sys.argv[1])
print(spot.solve_game(game))
"""


def run(cmd: Sequence[str], env: dict[str, str], cwd: str | None = None,
        memory: int | None = None) -> dict[str, Any]:
    """Run ``cmd`` to completion; wall seconds, peak RSS (MB), exit code, output.

    The child runs outside the source tree (``python -c`` puts its working
    directory first on the path, which would shadow the baseline's packages).
    """
    cwd = cwd or tempfile.gettempdir()
    start = time.perf_counter()
    def cap() -> None:  # the machine is shared: a child beyond ``memory`` fails instead
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))

    # The peak comes from GNU time when present: wait4's ru_maxrss starts from
    # the parent's resident size at fork, which this script's own arrays inflate.
    handle, peak_file = tempfile.mkstemp(suffix=".rss")
    os.close(handle)
    timed = [GNU_TIME, "-f", "%M", "-o", peak_file, *cmd] if GNU_TIME else list(cmd)
    proc = subprocess.Popen(
        timed, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=cwd, text=True,
        preexec_fn=cap if memory else None,
    )
    # communicate() reaps the child itself; wait4 first, reading the pipes in a thread.
    import threading

    out: dict[str, str] = {}

    def drain(name: str, stream: Any) -> None:
        out[name] = stream.read()

    threads = [
        threading.Thread(target=drain, args=("stdout", proc.stdout)),
        threading.Thread(target=drain, args=("stderr", proc.stderr)),
    ]
    for t in threads:
        t.start()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    for t in threads:
        t.join()
    proc.returncode = os.waitstatus_to_exitcode(status)
    peak_kb = float(usage.ru_maxrss)
    try:
        text = Path(peak_file).read_text().split()
        if text and text[-1].isdigit():
            peak_kb = float(text[-1])
    finally:
        os.unlink(peak_file)
    return {
        "wall": wall,
        "peak_mb": peak_kb / 1024,
        "code": proc.returncode,
        "stdout": out.get("stdout", ""),
        "stderr": out.get("stderr", ""),
    }


class Side:
    """One code base to measure: this tree, or a baseline commit unpacked beside it."""

    def __init__(self, name: str, pythonpath: str | None) -> None:
        self.name = name
        self.env = dict(ENV)
        if pythonpath:
            self.env["PYTHONPATH"] = pythonpath

    @staticmethod
    def unpack(rev: str, into: Path, name: str | None = None) -> Side:
        src = into / "src"
        src.mkdir(parents=True)
        archive = subprocess.run(
            ["git", "-C", str(ROOT), "archive", rev], capture_output=True, check=True
        ).stdout
        subprocess.run(["tar", "-x", "-C", str(src)], input=archive, check=True)
        # The package layout of pyproject.toml: hrli.compiler is compiler/, etc.
        shim = into / "shim" / "hrli"
        shim.mkdir(parents=True)
        for item in (src / "hrli").iterdir():
            (shim / item.name).symlink_to(item)
        for sub in ("compiler", "solver", "runtime", "grammars"):
            if (src / sub).is_dir():
                (shim / sub).symlink_to(src / sub)
        # Compile the baseline's .pyc files now, as an installation would have them.
        subprocess.run([sys.executable, "-m", "compileall", "-q", str(src)], check=False,
                       capture_output=True)
        side = Side(name or f"base {rev}", str(shim.parent))
        probe = subprocess.run(
            [sys.executable, "-c", "import hrli.driver; print(hrli.driver.__file__)"],
            capture_output=True, text=True, env=side.env, check=True, cwd=str(into),
        ).stdout.strip()
        if not probe.startswith(str(into)):
            raise SystemExit(f"baseline import picked up {probe}, not the unpacked commit")
        return side

    def compile(self, files: Sequence[str], out: str, extra: Sequence[str] = ()) -> dict[str, Any]:
        with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as handle:
            record_path = handle.name
        cmd = [sys.executable, "-c", _COMPILE_CHILD, record_path, "compile", *files,
               "-o", out, "--stats", "-q", *extra]
        res = run(cmd, self.env)
        try:
            records = json.loads(Path(record_path).read_text())["records"]
        except (OSError, ValueError):
            records = []
        finally:
            os.unlink(record_path)
        if res["code"] not in (0, 1):
            raise SystemExit(f"{self.name}: compile failed:\n{res['stderr'][-2000:]}")
        stages: dict[str, dict[str, float]] = {}
        for r in records:
            s = stages.setdefault(r["stage"], {"seconds": 0.0, "peak_mb": 0.0, "above_mb": 0.0})
            s["seconds"] += r["seconds"]
            s["peak_mb"] = max(s["peak_mb"], r["peak_mb"])
            s["above_mb"] = max(s["above_mb"], r["peak_mb"] - r["start_mb"])
        stats = json.loads(res["stdout"].strip().splitlines()[-1])
        # Resetting the peak counter per stage also resets the one wait4
        # reports, so the command's peak is the largest stage peak.
        peak = max([res["peak_mb"], *(s["peak_mb"] for s in stages.values())])
        return {"wall": res["wall"], "peak_mb": peak, "stages": stages,
                "stats": stats, "bytes": Path(out).stat().st_size}

    def verify(self, path: str, memory: int | None = None) -> dict[str, Any]:
        res = run([sys.executable, "-m", "hrli", "verify", path], self.env, memory=memory)
        if res["code"] not in (0, 1):
            if memory and ("MemoryError" in res["stderr"] or "memory" in res["stderr"].lower()):
                return {"wall": res["wall"], "peak_mb": res["peak_mb"], "ok": None}
            raise SystemExit(f"{self.name}: verify failed:\n{res['stderr'][-2000:]}")
        return {"wall": res["wall"], "peak_mb": res["peak_mb"], "ok": res["code"] == 0}

    def load(self, path: str) -> dict[str, Any]:
        res = run([sys.executable, "-c", _LOAD_CHILD, path], self.env)
        if res["code"] != 0:
            raise SystemExit(f"{self.name}: runtime load failed:\n{res['stderr'][-2000:]}")
        return {"wall": res["wall"], "peak_mb": res["peak_mb"]}

    def solve(self, game: str, out: str) -> dict[str, Any]:
        res = run([sys.executable, "-m", "hrli", "solve", game, "-o", out], self.env)
        if res["code"] not in (0, 1):
            raise SystemExit(f"{self.name}: solve failed:\n{res['stderr'][-2000:]}")
        return {"wall": res["wall"], "peak_mb": res["peak_mb"]}


def ratio(new: float, old: float | None) -> str:
    if old is None or old <= 0 or new <= 0:
        return ""
    return f"{new / old:6.2f}x"


def show_compile(label: str, new: dict[str, Any], old: dict[str, Any] | None) -> None:
    st = new["stats"]
    n, m = st["vertices"], st["edges"]
    print(f"\n{label}: {st['states']:,} states, {n:,} vertices, {m:,} edges")
    head = (f"  {'stage':10} {'s':>8} {'base s':>8} {'ratio':>7} | {'peak MB':>8} "
            f"{'base MB':>8} {'ratio':>7} | {'B/vertex':>8} {'B/edge':>7}")
    print(head)
    for stage in STAGES:
        s = new["stages"].get(stage)
        if s is None:
            continue
        b = old["stages"].get(stage) if old else None
        above = s["above_mb"] * 2**20
        print(
            f"  {stage:10} {s['seconds']:8.2f} {b['seconds'] if b else float('nan'):8.2f} "
            f"{ratio(s['seconds'], b['seconds'] if b else None):>7} | {s['peak_mb']:8.0f} "
            f"{b['peak_mb'] if b else float('nan'):8.0f} "
            f"{ratio(s['peak_mb'], b['peak_mb'] if b else None):>7} | "
            f"{above / max(n, 1):8.0f} {above / max(m, 1):7.1f}"
        )
    row("whole command", new, old)
    print(f"  {'templates file MB':24} {new['bytes'] / 1e6:9.1f}"
          + (f" {old['bytes'] / 1e6:9.1f} {ratio(new['bytes'], old['bytes']):>7}" if old else ""))


def row(label: str, new: dict[str, Any], old: dict[str, Any] | None) -> None:
    text = f"  {label:24} {new['wall']:8.2f} s"
    if old:
        text += f" (base {old['wall']:8.2f} s {ratio(new['wall'], old['wall'])})"
    text += f"  {new['peak_mb']:7.0f} MB"
    if old:
        text += f" (base {old['peak_mb']:7.0f} MB {ratio(new['peak_mb'], old['peak_mb'])})"
    print(text)


def grid_case(n: int, sides: list[Side], tmp: Path, fmt: str, verify_limit: int,
              memory: int | None = None, verifier: Side | None = None) -> None:
    files = write_gridworld(n, tmp / f"grid{n}")
    results: dict[str, dict[str, Any]] = {}
    outs: dict[str, str] = {}
    for side in sides:
        key = "base" if side.name.startswith("base") else "new"
        ext = "json" if key == "base" or fmt == "json" else "bin"
        outs[key] = str(tmp / f"grid{n}-{key}.templates.{ext}")
        results[key] = side.compile(files, outs[key])
    new, old = results["new"], results.get("base")
    show_compile(f"grid{n} ({n}x{n} gridworld, `hrli compile`)", new, old)
    sys.stdout.flush()
    for side in sides:
        key = "base" if side.name.startswith("base") else "new"
        if key == "new" and verifier is not None:
            # Another commit's verifier on this tree's file: the verifier's own change,
            # with the same file format and loader work on both sides.
            results["other"] = verifier.verify(outs[key], memory)
        if key == "base" and results[key]["stats"]["edges"] > verify_limit:
            # The baseline's JSON verifier needs more than 12 GB here.
            results[key]["verify"] = results[key]["load"] = None
        else:
            results[key]["verify"] = side.verify(outs[key], memory)
            results[key]["load"] = side.load(outs[key])
        os.unlink(outs[key])
    skipped = " (baseline skipped beyond --verify-limit edges)" if old and not old["verify"] else ""
    row("hrli verify" + skipped[:0], new["verify"], old["verify"] if old else None)
    if verifier is not None:
        other = results["other"]
        row(f"  {verifier.name}, same file", new["verify"], other)
        if other["ok"] is None:
            print(f"  ({verifier.name} stopped at the {memory / 2**30:.0f} GiB cap)"
                  if memory else "")
    row("runtime load", new["load"], old["load"] if old else None)
    if skipped:
        print("  " + skipped.strip())
    if new["verify"]["ok"] is None:
        print(f"  hrli verify stopped: it needs more than the {memory / 2**30:.0f} GiB cap "
              "(--verify-memory)")
    elif not new["verify"]["ok"]:
        print("  VERIFY FAILED on the new templates")


def model_case(name: str, files: Sequence[str], sides: list[Side], tmp: Path, repeat: int) -> None:
    results: dict[str, dict[str, Any]] = {}
    for side in sides:
        key = "base" if side.name.startswith("base") else "new"
        out = str(tmp / f"{name}-{key}.templates.json")
        side.compile(files, out)  # warm-up: .pyc files, page cache
        runs = [side.compile(files, out) for _ in range(repeat)]
        med = dict(runs[0])
        med["wall"] = statistics.median(r["wall"] for r in runs)
        med["peak_mb"] = max(r["peak_mb"] for r in runs)
        med["stages"] = {
            s: {k: statistics.median(r["stages"][s][k] for r in runs) for k in runs[0]["stages"][s]}
            for s in runs[0]["stages"]
        }
        results[key] = med
    show_compile(f"{name} (bench/compile.py model, median of {repeat})", results["new"],
                 results.get("base"))


def random_game_case(n: int, sides: list[Side], tmp: Path, spot: bool) -> None:
    from solve import random_game

    from hrli.solver.pgsolver import write_pgsolver

    path = tmp / f"rand{n}.pg"
    path.write_text(write_pgsolver(random_game(n), start=False))
    size = path.stat().st_size
    print(f"\nrand{n // 1000}k (random game, {n:,} vertices, pgsolver {size / 1e6:.0f} MB)")
    results = {}
    for side in sides:
        key = "base" if side.name.startswith("base") else "new"
        # This tree writes the binary encoding (what a game this size gets).
        ext = "json" if key == "base" else "bin"
        results[key] = side.solve(str(path), str(tmp / f"rand-{key}.templates.{ext}"))
    row("hrli solve", results["new"], results.get("base"))
    if spot:
        res = run([sys.executable, "-c", _SPOT_CHILD, str(path)], ENV)
        if res["code"] != 0:
            raise SystemExit(f"spot failed: {res['stderr'][-1000:]}")
        row("Spot solve_game", res, None)
        print(f"  hrli / Spot: wall {ratio(results['new']['wall'], res['wall'])}, "
              f"memory {ratio(results['new']['peak_mb'], res['peak_mb'])}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="grid3,grid4,grid5,rand700k,gridworld,overcooked")
    ap.add_argument("--baseline", default=BASELINE, help="commit to compare with")
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--new", metavar="REV",
                    help="measure this commit instead of the working tree (unpacked like the "
                    "baseline, so the tree may change while the bench runs)")
    ap.add_argument("--no-spot", action="store_true")
    ap.add_argument("--format", choices=("bin", "json"), default="bin",
                    help="templates encoding of this tree's grid compiles (default bin)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--verify-memory", type=float, default=6.0, metavar="GIB",
                    help="address-space cap of each `hrli verify` child (default 6)")
    ap.add_argument("--verify-baseline", metavar="REV",
                    help="also run REV's `hrli verify` on the templates file this tree wrote "
                    "(same file and run; e.g. the commit before the vectorised verifier)")
    ap.add_argument("--verify-limit", type=int, default=5_000_000,
                    help="verify and load the baseline's files only up to this many edges "
                    "(its JSON verifier needs over 12 GB on the 5x5 grid)")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT / "bench"))
    from compile import MODELS

    with tempfile.TemporaryDirectory(prefix="hrli-scale-") as tmp_name:
        tmp = Path(tmp_name)
        sides = [Side.unpack(args.new, tmp / "new", "new") if args.new else Side("new", None)]
        if not args.no_baseline:
            sides.append(Side.unpack(args.baseline, tmp / "baseline"))
        verifier = (Side.unpack(args.verify_baseline, tmp / "verifier",
                                f"verifier of {args.verify_baseline}")
                    if args.verify_baseline else None)
        print(f"new: {args.new or str(ROOT) + ' (this tree)'}; baseline: "
              f"{'none' if args.no_baseline else args.baseline}; {os.cpu_count()} cores")
        for case in args.cases.split(","):
            if case.startswith("grid") and case[4:].isdigit():
                grid_case(int(case[4:]), sides, tmp, args.format, args.verify_limit,
                          int(args.verify_memory * 2**30), verifier)
            elif case.startswith("rand") and case.endswith("k"):
                random_game_case(int(case[4:-1]) * 1000, sides, tmp, not args.no_spot)
            elif case in ("gridworld", "overcooked"):
                for name, (*files, _target) in MODELS.items():
                    if name.startswith(case):
                        model_case(name, [str(ROOT / f) for f in files], sides, tmp,
                                   args.repeat)
            else:
                raise SystemExit(f"unknown case {case!r}")
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
