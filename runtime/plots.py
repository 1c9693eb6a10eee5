"""Figures in the style of the paper's Fig. 3 (matplotlib, Agg backend), drawn from the CSVs.

Per scenario (from ``timeseries.csv``), one panel per α plus the no-feedback
baseline: the robot's, the human's and the joint satisfaction (blue,
orange, green, as in the paper) and the feedback frequency (red) over
moves, each the mean over runs with a shaded band of ± one standard
deviation across runs; the non-adaptive baseline is drawn dashed in the
same panel.  The summary figure (from ``summary.csv``) plots the end-of-run
values against α, with the same bands.  The figures read only the tables,
so a figure can be redrawn from the CSVs alone.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from hrli.fileio import OutputFile  # noqa: E402

if TYPE_CHECKING:
    from hrli.runtime.experiment import Scenario

Table = Sequence[Mapping[str, str]]

COLOURS = {"robot": "tab:blue", "human": "tab:orange", "both": "tab:green", "feedback": "tab:red"}
BAND = 0.15  # opacity of the ± sd bands


def _num(text: str | None) -> float:
    return float(text) if text not in (None, "") else math.nan


def _alpha(row: Mapping[str, str]) -> float | None:
    return None if row.get("alpha", "") == "" else float(row["alpha"])


def _save(fig: Any, path: Path) -> None:
    try:
        with OutputFile(path, binary=True) as out:
            fig.savefig(out.handle, format="png", dpi=110)
    finally:
        plt.close(fig)


def _labels(scen: Scenario) -> tuple[str, str]:
    if scen.soup is not None:
        return "% of soups meeting the recipe", "soups"
    return "% of moves reaching a goal", "goals"


def _band(ax: Any, xs: Sequence[float], mean: Sequence[float], sd: Sequence[float],
          colour: str, style: str, lw: float) -> None:
    """The mean as a line, mean ± sd as a shaded band (clipped to 0–100)."""
    ax.plot(xs, mean, style, color=colour, lw=lw)
    low = [max(0.0, m - d) if not math.isnan(d) else m for m, d in zip(mean, sd, strict=True)]
    high = [min(100.0, m + d) if not math.isnan(d) else m for m, d in zip(mean, sd, strict=True)]
    ax.fill_between(xs, low, high, color=colour, alpha=BAND if style == "-" else BAND / 2,
                    lw=0)


def scenario_figure(scen: Scenario, rows: Table, path: Path) -> None:
    """``rows``: the scenario's lines of ``timeseries.csv`` (as ``csv.DictReader`` gives them)."""
    alphas = sorted({a for r in rows if (a := _alpha(r)) is not None})
    panels: list[tuple[str, Table, Table]] = []
    for a in alphas:
        main = [r for r in rows if r["variant"] == "adaptive" and _alpha(r) == a]
        fixed = [r for r in rows if r["variant"] == "non-adaptive" and _alpha(r) == a]
        panels.append((f"α = {a:.2f}", main, fixed))
    nofb = [r for r in rows if r["variant"] == "no-feedback"]
    if nofb:
        panels.append(("no feedback", nofb, []))
    ncols = 4
    nrows = max(1, math.ceil(len(panels) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(4 * ncols, 2.8 * nrows), squeeze=False,
                             sharex=True, sharey=True)
    ylabel, _ = _labels(scen)
    for k, ax in enumerate(axes.flat):
        if k >= len(panels):
            ax.axis("off")
            continue
        title, adaptive, fixed_strategy = panels[k]
        pairs: tuple[tuple[Table, str], ...] = ((adaptive, "-"), (fixed_strategy, "--"))
        for points, style in pairs:
            if not points:
                continue
            moves = [int(r["move"]) for r in points]
            for who in ("robot", "human", "both", "feedback"):
                scale = 100.0 if who == "feedback" else 1.0
                mean = [scale * _num(r[who]) for r in points]
                sd = [scale * _num(r.get(f"{who}_sd")) for r in points]
                _band(ax, moves, mean, sd, COLOURS[who], style,
                      1.0 if who == "feedback" else 1.4)
        ax.set_title(title, fontsize=9)
        ax.set_ylim(-3, 103)
        ax.grid(alpha=0.3)
        if k % ncols == 0:
            ax.set_ylabel(ylabel, fontsize=8)
        if k // ncols == nrows - 1:
            ax.set_xlabel("moves", fontsize=8)
    handles = [
        plt.Line2D([], [], color=COLOURS["robot"], label="robot"),
        plt.Line2D([], [], color=COLOURS["human"], label="human"),
        plt.Line2D([], [], color=COLOURS["both"], label="both"),
        plt.Line2D([], [], color=COLOURS["feedback"], label="feedback (% of human turns)"),
        plt.Line2D([], [], color="grey", ls="--", label="non-adaptive robot"),
        plt.Rectangle((0, 0), 1, 1, color="grey", alpha=BAND * 2, label="± 1 sd over runs"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=6, fontsize=8, frameon=False)
    desc = f" — {scen.description}" if scen.description else ""
    fig.suptitle(f"{scen.name}{desc} (mean over runs)", fontsize=10)
    fig.tight_layout(rect=(0, 0.05, 1, 0.96))
    _save(fig, path)


def summary_figure(name: str, scenarios: Sequence[Scenario], rows: Table, path: Path) -> None:
    """``rows``: the lines of ``summary.csv`` (as ``csv.DictReader`` gives them)."""
    fig, axes = plt.subplots(1, len(scenarios), figsize=(4.5 * len(scenarios), 3.4),
                             squeeze=False)
    for ax, scen in zip(axes.flat, scenarios, strict=False):
        mine = [r for r in rows if r["scenario"] == scen.name]
        soup = scen.soup is not None
        keys = (("robot_pct", "human_pct", "both_pct") if soup else
                ("robot_goal_frequency", "human_goal_frequency", "both_goal_frequency"))
        scale = 1.0 if soup else 100.0
        for variant, style in (("adaptive", "-o"), ("non-adaptive", "--x")):
            sel = sorted((r for r in mine if r["variant"] == variant and _alpha(r) is not None),
                         key=lambda r: _alpha(r) or 0.0)
            if not sel:
                continue
            alphas = [_alpha(r) or 0.0 for r in sel]
            for key, who in (*zip(keys, ("robot", "human", "both"), strict=True),
                             ("feedback_frequency", "feedback")):
                k = 100.0 if who == "feedback" else scale
                mean = [k * _num(r[f"{key}_mean"]) for r in sel]
                sd = [k * _num(r[f"{key}_sd"]) for r in sel]
                ax.plot(alphas, mean, style, color=COLOURS[who], ms=3,
                        lw=1.0 if who == "feedback" else 1.2)
                if variant == "adaptive":
                    _band(ax, alphas, mean, sd, COLOURS[who], "-", 0.0)
        for r in mine:
            if r["variant"] != "no-feedback":
                continue
            for key, who in zip(keys, ("robot", "human", "both"), strict=True):
                value = scale * _num(r[f"{key}_mean"])
                if not math.isnan(value):
                    ax.axhline(value, color=COLOURS[who], ls=":", lw=1.0)
        ax.set_title(scen.name, fontsize=10)
        ax.set_xlabel("feedback threshold α")
        ax.set_ylim(-3, 103)
        ax.grid(alpha=0.3)
    axes.flat[0].set_ylabel("% (end of run, mean over runs)")
    handles = [
        plt.Line2D([], [], color=COLOURS["robot"], label="robot"),
        plt.Line2D([], [], color=COLOURS["human"], label="human"),
        plt.Line2D([], [], color=COLOURS["both"], label="both"),
        plt.Line2D([], [], color=COLOURS["feedback"], label="feedback"),
        plt.Line2D([], [], color="grey", ls="-", marker="o", ms=3, label="adaptive"),
        plt.Line2D([], [], color="grey", ls="--", marker="x", ms=3, label="non-adaptive"),
        plt.Line2D([], [], color="grey", ls=":", label="no feedback"),
        plt.Rectangle((0, 0), 1, 1, color="grey", alpha=BAND * 2, label="± 1 sd (adaptive)"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=8, fontsize=8, frameon=False)
    fig.suptitle(f"{name}: outcome against the feedback threshold", fontsize=10)
    fig.tight_layout(rect=(0, 0.08, 1, 0.94))
    _save(fig, path)
