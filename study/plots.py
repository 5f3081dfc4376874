"""``study plots``: the thesis's figures as PNG files, headless (matplotlib's Agg).

* ``learning_<variant>.png``: mean line and standard-deviation shade over seeds
  of episode steps and total reward against timesteps, one line per approach
  (thesis figures 16 and 18);
* ``routes_table1.png`` to ``routes_table3.png``: the first diagonal run of each
  column over a drawing of the field, in the thesis's colours: direct control
  (no RL) red, the control approach magenta, single component yellow
  (figures 15, 20, 21);
* ``heading_near_target.png``: heading error against distance to the target on
  the last metre of the diagonal, for the angle variants (figure 17).

The routes and headings are read from each run directory's ``runs.mcap``
(``study.logs``): no model is loaded and no episode is rerun.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle, Rectangle
from matplotlib.ticker import FuncFormatter

from sim.field import Field, get_field
from study import atomic, logs
from sim.entities import Target
from study.tables import TABLES, _column_runs, _pick, load_runs

COLORS = {"no_rl": "red", "control": "magenta", "direct": "gold", "bestknown": "deepskyblue", "bangbang": "white"}
LABELS = {"no_rl": "direct control (no RL)", "control": "path planning for a given control", "direct": "single component",
          "bestknown": "best known planner", "bangbang": "bang-bang follower"}
FIELD = get_field("hardware")
DIAGONAL_TARGET = Target(*FIELD.diagonal_end_m, 0.0)
GRID_POINTS = 60


def _save(figure: plt.Figure, path: Path) -> None:
    with atomic.replacing(path) as temporary:
        figure.savefig(temporary, format="png", dpi=110, bbox_inches="tight", metadata={"Software": None})
    plt.close(figure)


def _binned(curve: dict[str, list], key: str, grid: np.ndarray) -> np.ndarray:
    """The curve's mean value per timestep bin (NaN where a bin has no episode)."""
    timesteps = np.asarray(curve["timestep"])
    values = np.asarray(curve[key], dtype=float)
    index = np.searchsorted(grid, timesteps, side="left").clip(0, len(grid) - 1)
    sums = np.bincount(index, weights=values, minlength=len(grid))
    counts = np.bincount(index, minlength=len(grid))
    with np.errstate(invalid="ignore"):
        return np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)


def learning_curves(runs: list[dict[str, Any]], out_dir: Path) -> list[Path]:
    written = []
    variants = sorted({r["stage"]["variant"] for r in runs if r["stage"]["policy"] == "learned" and "curve" in r})
    for variant in variants:
        figure, axes = plt.subplots(1, 2, figsize=(11, 4))
        for approach in ("control", "direct"):
            members = [m for m in _pick(runs, variant, approach) if "curve" in m and m["curve"]["timestep"]]
            if not members:
                continue
            last = max(m["curve"]["timestep"][-1] for m in members)
            grid = np.linspace(last / GRID_POINTS, last, GRID_POINTS)
            for axis, key, title in ((axes[0], "steps", "episode steps"), (axes[1], "total_reward", "total reward")):
                stacked = np.vstack([_binned(m["curve"], key, grid) for m in members])
                with warnings.catch_warnings():  # a bin no seed reached is NaN, not an error
                    warnings.simplefilter("ignore", RuntimeWarning)
                    mean, std = np.nanmean(stacked, axis=0), np.nanstd(stacked, axis=0)
                axis.plot(grid, mean, color=COLORS[approach], label=f"{approach} ({len(members)} seeds)")
                axis.fill_between(grid, mean - std, mean + std, color=COLORS[approach], alpha=0.25)
                axis.set_title(title)
                axis.set_xlabel("timesteps")
                axis.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1000:g}k"))
        axes[0].legend()
        figure.suptitle(f"Learning curves: {variant}, target velocity zero (mean and std over seeds)")
        path = out_dir / f"learning_{variant}.png"
        _save(figure, path)
        written.append(path)
    return written


def draw_field(axis: plt.Axes, field: Field) -> None:
    axis.set_facecolor("#1e6e2d")
    hl, hw = field.half_length_m, field.half_width_m
    axis.add_patch(Rectangle((-hl, -hw), field.length_m, field.width_m, fill=False, color="white"))
    axis.plot([0, 0], [-hw, hw], color="white", lw=1)
    axis.add_patch(Circle((0, 0), 0.5, fill=False, color="white"))
    for side in (-1, 1):
        x = side * hl if side < 0 else hl - field.penalty_depth_m
        axis.add_patch(Rectangle((x, -field.penalty_width_m / 2), field.penalty_depth_m, field.penalty_width_m,
                                 fill=False, color="white"))
    axis.set_xlim(-field.wall_half_length_m, field.wall_half_length_m)
    axis.set_ylim(-field.wall_half_width_m, field.wall_half_width_m)
    axis.set_aspect("equal")


def _first_run(run: dict[str, Any], situation: str) -> logs.RunTrace:
    """The first diagonal run of ``situation``, read from the run directory's trajectory log."""
    name = f"diagonal/{situation}/0"
    return logs.read_log(Path(run["dir"]) / "runs.mcap", runs=[name]).traces[name]


def route_figures(runs: list[dict[str, Any]], out_dir: Path) -> list[Path]:
    field = FIELD
    written = []
    for name, (title, variant, situation, columns, _, _) in TABLES.items():
        figure, axis = plt.subplots(figsize=(8, 5.6))
        draw_field(axis, field)
        for column in columns:
            chosen = _column_runs(runs, variant, column)
            if not chosen:
                continue
            route = _first_run(chosen[0], situation)
            dashed = column in ("bestknown", "bangbang")  # the planners without learning, drawn thin
            axis.plot(route.x, route.y, "--" if dashed else "-", color=COLORS[column], lw=1.2 if dashed else 2,
                      label=LABELS[column])
        axis.plot(DIAGONAL_TARGET.x, DIAGONAL_TARGET.y, "o", color="orange", ms=10)
        axis.arrow(DIAGONAL_TARGET.x, DIAGONAL_TARGET.y, 0.25 * math.cos(DIAGONAL_TARGET.theta),
                   0.25 * math.sin(DIAGONAL_TARGET.theta), color="red", width=0.02)
        axis.legend(loc="lower right", fontsize=8)
        axis.set_title(f"Routes, {title.split(': ', 1)[1]} (run 1)")
        path = out_dir / f"routes_{name}.png"
        _save(figure, path)
        written.append(path)
    return written


def heading_figure(runs: list[dict[str, Any]], out_dir: Path) -> Path:
    figure, axis = plt.subplots(figsize=(7, 4.5))
    for variant, style in (("angle_adjust_radius", ":"), ("angle_none", "--"), ("angle_full_path", "-"), ("final", "-.")):
        for approach in ("control", "direct"):
            chosen = _pick(runs, variant, approach)
            if not chosen:
                continue
            route = _first_run(chosen[0], "right_angle")
            distance = np.hypot(DIAGONAL_TARGET.x - route.x, DIAGONAL_TARGET.y - route.y)
            error = np.degrees(np.abs(np.angle(np.exp(1j * (route.theta - DIAGONAL_TARGET.theta)))))
            near = distance <= 1.0
            axis.plot(distance[near], error[near], style, color=COLORS[approach], label=f"{variant}, {approach}")
    axis.invert_xaxis()
    axis.set_xlabel("distance to target (m)")
    axis.set_ylabel("heading error (degrees)")
    axis.set_title("Heading near the target, diagonal run 1, angle right from the start")
    axis.legend(fontsize=7)
    path = out_dir / "heading_near_target.png"
    _save(figure, path)
    return path


def write_plots(runs_dir: Path, out_dir: Path) -> list[Path]:
    runs = load_runs(runs_dir)
    return [*learning_curves(runs, out_dir), *route_figures(runs, out_dir), heading_figure(runs, out_dir)]
