"""Figures in the style of the paper's Fig. 3 (matplotlib, Agg backend).

Per scenario, one panel per α plus the no-feedback baseline: the mean over
runs of the robot's, the human's and the joint satisfaction (blue, orange,
green, as in the paper) and the feedback frequency (red, right axis) over
moves; the non-adaptive baseline is drawn dashed in the same panel.  The
summary figure plots the final values against α.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from hrli.fileio import OutputFile  # noqa: E402

if TYPE_CHECKING:
    from hrli.runtime.experiment import RunRow, Scenario

COLOURS = {"robot": "tab:blue", "human": "tab:orange", "both": "tab:green", "feedback": "tab:red"}


def _mean(xs: Sequence[float]) -> float:
    vals = [x for x in xs if not math.isnan(x)]
    return sum(vals) / len(vals) if vals else math.nan


def _curves(rows: Sequence[RunRow]) -> tuple[list[int], list[list[float]]]:
    if not rows:
        return [], [[], [], [], []]
    moves = [p[0] for p in rows[0].series]
    cols = [[_mean([r.series[i][j] for r in rows]) for i in range(len(moves))] for j in range(1, 5)]
    return moves, cols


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


def scenario_figure(scen: Scenario, rows: Sequence[RunRow], path: Path) -> None:
    """One scenario's figure (each metric against α, one line per variant) written to ``path``."""
    alphas = sorted({r.alpha for r in rows if r.alpha is not None})
    panels: list[tuple[str, list[RunRow], list[RunRow]]] = []
    for a in alphas:
        main = [r for r in rows if r.variant == "adaptive" and r.alpha == a]
        fixed = [r for r in rows if r.variant == "non-adaptive" and r.alpha == a]
        panels.append((f"α = {a:.2f}", main, fixed))
    nofb = [r for r in rows if r.variant == "no-feedback"]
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
        title, main, fixed = panels[k]
        for runs, style in ((main, "-"), (fixed, "--")):
            if not runs:
                continue
            moves, (rob, hum, both, fb) = _curves(runs)
            ax.plot(moves, rob, style, color=COLOURS["robot"], lw=1.4)
            ax.plot(moves, hum, style, color=COLOURS["human"], lw=1.4)
            ax.plot(moves, both, style, color=COLOURS["both"], lw=1.4)
            ax.plot(moves, [100 * x for x in fb], style, color=COLOURS["feedback"], lw=1.0,
                    alpha=0.8)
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
    ]
    fig.legend(handles=handles, loc="lower center", ncol=5, fontsize=8, frameon=False)
    desc = f" — {scen.description}" if scen.description else ""
    fig.suptitle(f"{scen.name}{desc} (mean over runs)", fontsize=10)
    fig.tight_layout(rect=(0, 0.05, 1, 0.96))
    _save(fig, path)


def summary_figure(name: str, scenarios: Sequence[Scenario], rows: Sequence[RunRow],
                   path: Path) -> None:
    """The figure comparing all scenarios of an experiment, written to ``path``."""
    fig, axes = plt.subplots(1, len(scenarios), figsize=(4.5 * len(scenarios), 3.4),
                             squeeze=False)
    for ax, scen in zip(axes.flat, scenarios, strict=False):
        mine = [r for r in rows if r.scenario == scen.name]
        soup = scen.soup is not None
        keys = (("robot_pct", "human_pct", "both_pct") if soup else
                ("robot_goal_frequency", "human_goal_frequency", "both_goal_frequency"))
        scale = 1.0 if soup else 100.0
        for variant, style in (("adaptive", "-o"), ("non-adaptive", "--x")):
            sel = [r for r in mine if r.variant == variant and r.alpha is not None]
            alphas = sorted({r.alpha for r in sel if r.alpha is not None})
            if not alphas:
                continue
            for key, who in zip(keys, ("robot", "human", "both"), strict=True):
                ys = [_mean([scale * float(r.summary[key]) for r in sel
                             if r.alpha == a and r.summary[key] is not None] or [math.nan])
                      for a in alphas]
                ax.plot(alphas, ys, style, color=COLOURS[who], ms=3, lw=1.2)
            fb = [_mean([100 * r.summary["feedback_frequency"] for r in sel if r.alpha == a])
                  for a in alphas]
            ax.plot(alphas, fb, style, color=COLOURS["feedback"], ms=3, lw=1.0)
        nofb = [r for r in mine if r.variant == "no-feedback"]
        for key, who in zip(keys, ("robot", "human", "both"), strict=True):
            vals = [scale * float(r.summary[key]) for r in nofb if r.summary[key] is not None]
            if vals:
                ax.axhline(_mean(vals), color=COLOURS[who], ls=":", lw=1.0)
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
    ]
    fig.legend(handles=handles, loc="lower center", ncol=7, fontsize=8, frameon=False)
    fig.suptitle(f"{name}: outcome against the feedback threshold", fontsize=10)
    fig.tight_layout(rect=(0, 0.08, 1, 0.94))
    _save(fig, path)
