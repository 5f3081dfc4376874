"""``study plots``: the thesis's figures as PNG files, headless (matplotlib's Agg).

* ``learning_<variant>.png``: the IQM over seeds of episode steps and total
  reward against timesteps, with its 95 % bootstrap band, one line per
  approach (thesis figures 16 and 18; the residual approach's in its own
  design's figure);
* ``routes_table1.png`` to ``routes_table3.png``: the first diagonal run of each
  column over a drawing of the field, in the thesis's colours: direct control
  (no RL) red, the control approach magenta, single component yellow
  (figures 15, 20, 21);
* ``heading_near_target.png``: heading error against distance to the target on
  the last metre of the diagonal, for the angle variants (figure 17);
* ``profile_table1.png`` to ``profile_table3.png`` and ``profile_ablation.png``:
  performance profiles (Agarwal et al. 2021), the fraction of runs whose time
  over the bound is at most tau, for every planner of a table on its diagonal
  runs and for every design and planner on the random targets;
* ``pass_run.png`` (with Table 4's runs): pass-like run 1 of the bang-bang
  follower and of each approach's ``final`` planner trained with random target
  velocities: the routes with the target's position, heading and motion, and
  the speed profiles against the target's speed.

The routes and headings are read from each run directory's ``runs.mcap``
(``study.scoring.logs``): no model is loaded and no episode is rerun.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle, Rectangle
from matplotlib.ticker import FuncFormatter

from sim.field import Field, get_field
from study import atomic
from study.scoring import logs
from sim.entities import Target
from study.report.stats import performance_profile, stratified_interval
from study.report.tables import DESIGN_COLUMNS, TABLES, absent_note, column_runs, evaluated_runs, learned_runs, run_ratios

COLORS = {"no_rl": "red", "control": "magenta", "direct": "gold", "residual": "limegreen", "bestknown": "deepskyblue",
          "bangbang": "white", "control_time_to_go": "darkviolet", "direct_time_to_go": "darkorange"}
LABELS = {"no_rl": "direct control (no RL)", "control": "path planning for a given control", "direct": "single component",
          "residual": "residual over the follower", "bestknown": "best known planner", "bangbang": "bang-bang follower"}
LABELS.update({column: f"{LABELS[approach]}, {design}" for column, (approach, design) in DESIGN_COLUMNS.items()})
"""Each planner's legend label; a design's own columns (``DESIGN_COLUMNS``) are their approach's label and the design."""
LEARNED_APPROACHES = ("control", "direct", "residual")
"""The learned approaches, in the order the figures draw them (the residual approach trains ``final`` only)."""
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


BAND_RESAMPLES = 2000
"""Bootstrap resamples per bin of a learning curve's band (60 bins a curve: the figure's whole cost stays seconds)."""


def iqm_band(stacked: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per column of ``stacked`` (seeds x bins, NaN where a seed has no episode in the bin): the IQM over the seeds
    and its 95 % bootstrap interval (the seeds resampled); NaN where no seed has the bin."""
    middle, low, high = (np.full(stacked.shape[1], np.nan) for _ in range(3))
    for column in range(stacked.shape[1]):
        values = stacked[:, column][~np.isnan(stacked[:, column])]
        if values.size:
            middle[column], low[column], high[column] = stratified_interval(
                [values], resamples=BAND_RESAMPLES, seed=column)
    return middle, low, high


PROFILE_TAUS = np.linspace(1.0, 3.0, 201)
"""Time over the bound from 1 (the bound itself) to 3: where every planner's profile rises."""


def _profile(axis: plt.Axes, ratios: list[float | None], label: str, color, dashed: bool = False) -> None:
    axis.step(PROFILE_TAUS, performance_profile(ratios, PROFILE_TAUS), where="post", color=color,
              ls="--" if dashed else "-", lw=1.2 if dashed else 1.8, label=f"{label} ({len(ratios)} runs)")


def _profile_axis(axis: plt.Axes, title: str) -> None:
    axis.set_xlabel("tau: time / lower bound")
    axis.set_ylabel("fraction of runs at most tau")
    axis.set_ylim(-0.02, 1.02)
    axis.set_title(title)
    axis.legend(fontsize=7, loc="lower right")


def profile_figures(runs: list[dict[str, Any]], out_dir: Path) -> list[Path]:
    """Performance profiles (Agarwal et al. 2021): the fraction of runs whose time over the bound is at most tau
    (a timeout never is), every planner of each table on its diagonal runs (all seeds), and every design and
    planner on the ablation's random targets at rest; a profile higher and further left is the better planner."""
    written = []
    for name, (title, variant, situation, columns, _, _) in TABLES.items():
        present = [(column, chosen) for column in columns if (chosen := column_runs(runs, variant, column))]
        if not present:
            continue
        figure, axis = plt.subplots(figsize=(7, 4.5))
        for column, chosen in present:
            ratios = [ratio for run in chosen for ratio in run_ratios(run, situation)]
            _profile(axis, ratios, LABELS[column], COLORS[column] if column != "bangbang" else "black",
                     dashed=column in ("bestknown", "bangbang"))
        _profile_axis(axis, f"Performance profiles, {title.split(': ', 1)[1]}")
        absent = absent_note(runs, variant, columns)
        if absent is not None:
            figure.text(0.01, 0.005, textwrap.fill(absent, 110), fontsize=7, va="bottom")
        path = out_dir / f"profile_{name}.png"
        _save(figure, path)
        written.append(path)
    learned = sorted({r["stage"]["variant"] for r in runs if r["stage"]["policy"] == "learned"
                      and r["stage"]["target_velocity"] == "zero"})
    planners = [(LABELS[key], members, color) for key, members, color in (
        ("residual", [r for r in runs if r["stage"]["policy"] == "learned" and r["stage"]["approach"] == "residual"
                      and r["stage"]["target_velocity"] == "zero"], "limegreen"),
        ("no_rl", [r for r in runs if r["stage"]["policy"] == "no_rl"], "red"),
        ("bestknown", [r for r in runs if r["stage"]["policy"] == "bestknown"], "deepskyblue"),
        ("bangbang", [r for r in runs if r["stage"]["policy"] == "bangbang" and r["stage"]["target_velocity"] == "zero"],
         "black")) if members]
    if learned or planners:
        figure, axes = plt.subplots(1, 2, figsize=(13, 4.8), sharey=True)
        palette = plt.get_cmap("tab10")
        for axis, approach in zip(axes, ("control", "direct"), strict=True):
            for index, variant in enumerate(learned):
                members = learned_runs(runs, variant, approach)
                if members:
                    _profile(axis, [_random_ratio(r) for m in members for r in m["random_targets"]["runs"]],
                             variant, palette(index % 10))
            for label, members, color in planners:
                _profile(axis, [_random_ratio(r) for m in members for r in m["random_targets"]["runs"]], label, color,
                         dashed=label != LABELS["residual"])
            _profile_axis(axis, f"{approach}: random targets at rest (every seed)")
        figure.suptitle("Performance profiles of the ablation: time / lower bound on the evaluate stages' random targets")
        path = out_dir / "profile_ablation.png"
        _save(figure, path)
        written.append(path)
    return written


def _random_ratio(run: dict[str, Any]) -> float | None:
    return run["time_ms"] / run["bound_ms"] if run["completed"] and run.get("bound_ms") else None


def learning_curves(runs: list[dict[str, Any]], out_dir: Path) -> list[Path]:
    written = []
    variants = sorted({r["stage"]["variant"] for r in runs if r["stage"]["policy"] == "learned" and "curve" in r})
    for variant in variants:
        figure, axes = plt.subplots(1, 2, figsize=(11, 4))
        for approach in LEARNED_APPROACHES:
            members = [m for m in learned_runs(runs, variant, approach)  # the residual column's own design only
                       if m["stage"]["variant"] == variant and "curve" in m and m["curve"]["timestep"]]
            if not members:
                continue
            last = max(m["curve"]["timestep"][-1] for m in members)
            grid = np.linspace(last / GRID_POINTS, last, GRID_POINTS)
            for axis, key, title in ((axes[0], "steps", "episode steps"), (axes[1], "total_reward", "total reward")):
                stacked = np.vstack([_binned(m["curve"], key, grid) for m in members])
                middle, low, high = iqm_band(stacked)
                axis.plot(grid, middle, color=COLORS[approach], label=f"{approach} ({len(members)} seeds)")
                axis.fill_between(grid, low, high, color=COLORS[approach], alpha=0.25)
                axis.set_title(title)
                axis.set_xlabel("timesteps")
                axis.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1000:g}k"))
        axes[0].legend()
        figure.suptitle(f"Learning curves: {variant}, target velocity zero (IQM over seeds, 95 % bootstrap band)")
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
        if not any(column_runs(runs, variant, column) for column in columns):
            continue  # no route to draw: an older figure of this name is left as it was
        figure, axis = plt.subplots(figsize=(8, 5.6))
        draw_field(axis, field)
        for column in columns:
            chosen = column_runs(runs, variant, column)
            if not chosen:
                continue
            route = _first_run(chosen[0], situation)
            dashed = column in ("bestknown", "bangbang")  # the planners without learning, drawn thin
            axis.plot(route.x, route.y, "--" if dashed else "-", color=COLORS[column], lw=1.2 if dashed else 2,
                      label=LABELS[column])
        absent = absent_note(runs, variant, columns)
        if absent is not None:  # a reduced matrix: the figure says which routes it lacks
            figure.text(0.01, 0.005, textwrap.fill(absent, 120), fontsize=7, va="bottom")
        axis.plot(DIAGONAL_TARGET.x, DIAGONAL_TARGET.y, "o", color="orange", ms=10)
        axis.arrow(DIAGONAL_TARGET.x, DIAGONAL_TARGET.y, 0.25 * math.cos(DIAGONAL_TARGET.theta),
                   0.25 * math.sin(DIAGONAL_TARGET.theta), color="red", width=0.02)
        axis.legend(loc="lower right", fontsize=8)
        axis.set_title(f"Routes, {title.split(': ', 1)[1]} (run 1)")
        path = out_dir / f"routes_{name}.png"
        _save(figure, path)
        written.append(path)
    return written


HEADING_VARIANTS = (("angle_adjust_radius", ":"), ("angle_none", "--"), ("angle_full_path", "-"), ("final", "-."))


def heading_figure(runs: list[dict[str, Any]], out_dir: Path) -> Path | None:
    """Figure 17 for every angle design that has runs; None (nothing written) when none has."""
    drawn = [(variant, approach, style, chosen[0]) for variant, style in HEADING_VARIANTS
             for approach in ("control", "direct") if (chosen := learned_runs(runs, variant, approach))]
    if not drawn:
        return None
    figure, axis = plt.subplots(figsize=(7, 4.5))
    for variant, approach, style, run in drawn:
        route = _first_run(run, "right_angle")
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


PASS_RUN = "pass/0"
PASS_VARIANT = "final"


def pass_figure(runs: list[dict[str, Any]], out_dir: Path) -> Path | None:
    """Pass-like run 1 (``pass/0`` in runs.mcap): routes and speed profiles; None without such runs."""
    chosen = [("bangbang", r) for r in runs if r["stage"]["policy"] == "bangbang"
              and r["stage"]["target_velocity"] == "random" and "passes" in r]
    chosen += [(approach, members[0]) for approach in LEARNED_APPROACHES
               if (members := [m for m in learned_runs(runs, PASS_VARIANT, approach, "random") if "passes" in m])]
    if not chosen:
        return None
    traces = [(column, run, logs.read_log(Path(run["dir"]) / "runs.mcap", runs=[PASS_RUN]).traces[PASS_RUN])
              for column, run in chosen]
    target = traces[0][2].target[0]
    x, y, theta, v_x, v_y = target
    speed = math.hypot(v_x, v_y)
    figure, (field_axis, speed_axis) = plt.subplots(1, 2, figsize=(14, 5), gridspec_kw={"width_ratios": [1.4, 1]})
    draw_field(field_axis, FIELD)
    ux, uy = v_x / speed, v_y / speed
    reach = 2 * FIELD.wall_half_length_m
    field_axis.plot([x - reach * ux, x + reach * ux], [y - reach * uy, y + reach * uy], ":", color="orange", lw=1,
                    label="the target's line of motion")
    for column, run, trace in traces:
        label = LABELS[column] if column == "bangbang" else f"{LABELS[column]}, {PASS_VARIANT}"
        outcome = f"{float(trace.metadata['time_ms']):.0f} ms" if trace.completed else "timeout"
        dashed = column == "bangbang"
        field_axis.plot(trace.x, trace.y, "--" if dashed else "-", color=COLORS[column], lw=1.2 if dashed else 2,
                        label=f"{label} ({outcome})")
        speed_axis.plot(trace.time_ms, np.hypot(trace.v_x, trace.v_y), "--" if dashed else "-", color=COLORS[column]
                        if column != "bangbang" else "black", label=label)
        speed_axis.plot(trace.time_ms, trace.v_x * ux + trace.v_y * uy, ":", color=COLORS[column]
                        if column != "bangbang" else "black", lw=1)
    start = traces[0][2]
    field_axis.plot(start.x[0], start.y[0], "s", color="white", ms=7, label="start (at rest)")
    field_axis.plot(x, y, "o", color="orange", ms=10)
    field_axis.arrow(x, y, 0.4 * ux * speed, 0.4 * uy * speed, color="yellow", width=0.025,
                     label=f"target velocity ({speed:.2f} m/s)")
    field_axis.arrow(x, y, 0.25 * math.cos(theta), 0.25 * math.sin(theta), color="red", width=0.015,
                     label="target heading")
    field_axis.legend(loc="lower right", fontsize=7)
    field_axis.set_title("Route of pass-like run 1 (Table 4)")
    speed_axis.axhline(speed, color="orange", ls="--", lw=1, label="target speed")
    speed_axis.set_xlabel("time (ms)")
    speed_axis.set_ylabel("speed (m/s); dotted: along the target's motion")
    speed_axis.set_title("Speed profile")
    speed_axis.legend(fontsize=7)
    path = out_dir / "pass_run.png"
    _save(figure, path)
    return path


def write_plots(runs_dir: Path, out_dir: Path) -> list[Path]:
    """Every figure the evaluated runs allow (refused when there is none: no empty figure replaces a committed one).

    On a reduced matrix a figure with some runs is drawn with what is absent written under it; one with none
    (a table's routes, the headings, the pass run) is not written, and an older file of that name stays."""
    runs = evaluated_runs(runs_dir)
    passes = pass_figure(runs, out_dir)
    heading = heading_figure(runs, out_dir)
    return [*learning_curves(runs, out_dir), *route_figures(runs, out_dir), *profile_figures(runs, out_dir),
            *([heading] if heading is not None else []), *([passes] if passes is not None else [])]
