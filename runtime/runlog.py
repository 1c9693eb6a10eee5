"""An experiment's results on disk, run by run, so an interrupted experiment can be resumed.

``hrli experiment`` appends every finished run to ``runs.csv`` (its summary)
and ``series.csv`` (its metrics every ``stride`` moves) at once, series
first, so a run listed in ``runs.csv`` always has its whole series.  Each
line goes out in one write and is flushed, so Ctrl-C (or a crash) leaves
every finished run on disk; a last line cut short by a hard kill has no
line end and is dropped when the files are read back.  ``experiment.json``
holds the experiment's settings: ``--resume`` reads it, checks that the
settings asked for agree, and runs only the runs not yet in ``runs.csv``.

Numbers are written exactly (``repr``: the shortest text that reads back
as the same float), so summaries computed from the files after a resume
equal those of an experiment that ran without a break.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

from hrli.errors import HrliError
from hrli.fileio import write_text_atomic

RUN_KEY = ("scenario", "variant", "alpha", "run", "seed")
SERIES_COLUMNS = ("scenario", "variant", "alpha", "run", "move", "robot", "human", "both",
                  "feedback")
#: Series columns where an empty cell is NaN (no soup yet), not None.
METRIC_COLUMNS = frozenset({"robot", "human", "both", "feedback"})
#: Summary columns read back as integers, and as text; the others are floats.
INT_COLUMNS = frozenset({"moves", "soups", "run", "seed", "move"})
TEXT_COLUMNS = frozenset({"scenario", "variant", "status"})

Key = tuple[str, str, float | None, int]


def cell(x: Any) -> str:
    """A CSV cell: empty for None and NaN, floats exactly."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return ""
    if isinstance(x, float):
        return repr(x)
    return str(x)


def line(values: Iterable[Any]) -> str:
    """One CSV line (with its line end) of ``values``, each through :func:`cell`."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([cell(x) for x in values])
    return buf.getvalue()


def parse(column: str, text: str) -> Any:
    """The value :func:`cell` wrote for ``column`` (NaN for an empty series cell)."""
    if column in TEXT_COLUMNS:
        return text
    if text == "":
        return math.nan if column in METRIC_COLUMNS else None
    if column in INT_COLUMNS:
        return int(text)
    return float(text)


def _complete_lines(path: Path) -> list[str]:
    """The file's lines that end with a line break (a cut-short last line is dropped)."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return []
    except OSError as exc:
        raise HrliError(f"cannot read {path}: {exc.strerror}") from None
    lines = text.split("\n")
    return [x + "\n" for x in lines[:-1]]  # the part after the last "\n" is incomplete


class RunLog:
    """``runs.csv`` + ``series.csv`` + ``experiment.json`` in one output directory."""

    def __init__(self, out: Path, run_columns: Sequence[str]) -> None:
        self.out = out
        self.run_columns = tuple(run_columns)
        self.runs_path = out / "runs.csv"
        self.series_path = out / "series.csv"
        self.config_path = out / "experiment.json"
        self._runs: IO[str] | None = None
        self._series: IO[str] | None = None
        #: how many runs :meth:`start` wrote back
        self.kept = 0

    @property
    def runs_header(self) -> tuple[str, ...]:
        """The columns of ``runs.csv``: the run's key, then its summary."""
        return (*RUN_KEY, *self.run_columns)

    # -------------------------------------------------------------- settings
    def read_config(self) -> dict[str, Any] | None:
        """``experiment.json`` (name, settings, finished), or None when there is none."""
        try:
            data: dict[str, Any] = json.loads(self.config_path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:
            raise HrliError(f"cannot read {self.config_path}: {exc}") from None
        return data

    def write_config(self, config: Mapping[str, Any]) -> None:
        """Replace ``experiment.json`` atomically."""
        write_text_atomic(self.config_path, json.dumps(config, indent=1, sort_keys=True) + "\n")

    # -------------------------------------------------------------- reading
    def read(self) -> tuple[list[dict[str, Any]], dict[Key, list[tuple[Any, ...]]]]:
        """The finished runs (summary dicts) and their series, by run key."""
        lines = _complete_lines(self.runs_path)
        if not lines:
            return [], {}
        header = tuple(next(csv.reader([lines[0]])))
        if header != self.runs_header:
            raise HrliError(f"{self.runs_path}: not the runs table of this hrli (its header "
                            f"differs); choose another --out")
        runs = []
        for fields in csv.reader(lines[1:]):
            runs.append({c: parse(c, t) for c, t in zip(header, fields, strict=True)})
        series: dict[Key, list[tuple[Any, ...]]] = {}
        s_lines = _complete_lines(self.series_path)
        if s_lines:
            if tuple(next(csv.reader([s_lines[0]]))) != SERIES_COLUMNS:
                raise HrliError(f"{self.series_path}: not a series table of this hrli")
            for fields in csv.reader(s_lines[1:]):
                row = [parse(c, t) for c, t in zip(SERIES_COLUMNS, fields, strict=True)]
                key: Key = (row[0], row[1], row[2], row[3])
                series.setdefault(key, []).append(tuple(row[4:]))
        return runs, series

    # -------------------------------------------------------------- writing
    def start(self, kept: Sequence[tuple[Sequence[Any], Sequence[Sequence[Any]]]]) -> None:
        """Begin the files anew with the runs ``kept`` (summary cells, series rows) in them.

        Written atomically, so a run that was finished before survives even
        a break during this rewrite; then both files are open for appending.
        """
        self.kept = len(kept)
        runs = [line(self.runs_header)]
        series = [line(SERIES_COLUMNS)]
        for cells, points in kept:
            runs.append(line(cells))
            series.extend(line([*cells[:4], *p]) for p in points)
        write_text_atomic(self.series_path, "".join(series))
        write_text_atomic(self.runs_path, "".join(runs))
        self._series = open(self.series_path, "a", encoding="utf-8", newline="")  # noqa: SIM115
        self._runs = open(self.runs_path, "a", encoding="utf-8", newline="")  # noqa: SIM115

    def append(self, cells: Sequence[Any], points: Sequence[Sequence[Any]]) -> None:
        """One finished run: its series, then its summary line (each flushed)."""
        assert self._runs is not None and self._series is not None, "start() first"
        self._series.write("".join(line([*cells[:4], *p]) for p in points))
        self._series.flush()
        self._runs.write(line(cells))
        self._runs.flush()

    def close(self) -> None:
        """Close both tables (every line written is already flushed)."""
        for handle in (self._runs, self._series):
            if handle is not None:
                handle.close()
        self._runs = self._series = None


