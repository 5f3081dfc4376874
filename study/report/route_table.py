"""``routes.md``: every planner on the route benchmark's held-out routes, off the diagonal.

The evaluate stages time each planner on ``evaluate.route_runs`` runs of every held-out route
(``study.scoring.routes``: long runs, short hops with a half turn, sideways runs, runs near a wall,
U-turns; no training, model selection or A/B reads them). One column per planner, one row per route;
a cell gives the runs completed under the common criterion and their mean time over the run's lower
bound (x bound), over every seed's runs. Beneath them:

* ``complete``: every route's runs together;
* ``mean over routes``: the mean over routes of each route's mean time / bound (completed runs);
* ``IQM (95% CI)``: the interquartile mean of time / bound over all runs, a timeout slower than any,
  with its stratified bootstrap interval (each route a stratum, its runs the samples; Agarwal et al. 2021,
  ``study.report.stats``);
* one ``mean, <kind>`` row per kind of route;
* ``routes faster than no RL`` and ``routes faster than the faster hand-made planner`` (per route, the
  lower of the bang-bang follower's and the best known planner's mean): a route counts when the
  column's mean time / bound on it is lower, a route with a timeout counting as infinitely slow.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from study.report.stats import stratified_interval

HAND_MADE = ("bangbang", "bestknown")
"""The hand-made planners' column keys: the bang-bang follower and the best known planner."""
NO_RL = "no_rl"
BOOTSTRAP_SEED = 0

Column = tuple[str, str, Sequence[dict[str, Any]]]
"""(key, title, the planner's evaluated runs: one eval.json per seed)."""


def time_over_bound(run: dict[str, Any]) -> float | None:
    """One run's time over its lower bound; None for a timeout or a run without a bound."""
    if run.get("time_ms") is None or not run.get("bound_ms"):
        return None
    return run["time_ms"] / run["bound_ms"]


def _route_order(members: Sequence[dict[str, Any]]) -> list[tuple[str, str]]:
    """(route name, kind) in the order the evaluation ran them."""
    return list(dict.fromkeys((r["route"], r["kind"]) for r in members[0]["routes"]["runs"]))


def _per_route(members: Sequence[dict[str, Any]]) -> dict[str, list[float | None]]:
    """Each route's runs over every seed: time / bound, None for a timeout."""
    ratios: dict[str, list[float | None]] = {}
    for member in members:
        for run in member["routes"]["runs"]:
            ratios.setdefault(run["route"], []).append(time_over_bound(run))
    return ratios


def _mean(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if len(values) else None


def _route_score(ratios: Sequence[float | None]) -> float:
    """A route's mean time / bound, infinite when any run timed out: what the faster-than counts compare."""
    return math.inf if any(r is None for r in ratios) else float(np.mean(ratios))


def _cell(ratios: Sequence[float | None]) -> str:
    done = [r for r in ratios if r is not None]
    mean = _mean(done)
    return f"{len(done)}/{len(ratios)}" + ("" if mean is None else f", {mean:.2f}x")


def _text(value: float | None) -> str:
    if value is None:
        return "n/a"
    return "inf" if math.isinf(value) else f"{value:.2f}x"


def _faster(mine: dict[str, list[float | None]], others: list[dict[str, list[float | None]]],
            routes: list[str]) -> int:
    """The routes on which ``mine``'s score is below the lowest of ``others``'."""
    return sum(_route_score(mine[name]) < min(_route_score(o[name]) for o in others) for name in routes)


def route_table(columns: Sequence[Column]) -> tuple[list[str], list[list[str]], dict[str, Any]] | None:
    """The header, rows and metrics of routes.md; None when no column's runs have route runs.

    Columns whose runs lack route runs (an eval.json from before the route benchmark) are left out.
    """
    timed = [(key, title, members) for key, title, members in columns
             if members and all(m.get("routes", {}).get("runs") for m in members)]
    if not timed:
        return None
    order = _route_order(timed[0][2])
    names = [name for name, _ in order]
    ratios = {key: _per_route(members) for key, _, members in timed}
    for key, _, _ in timed:
        if set(ratios[key]) != set(names):
            raise ValueError(f"the {key} runs were timed on other routes than the {timed[0][0]} runs; "
                             f"re-evaluate every stage with the same study.scoring.routes")
    header = ["route", *[title for _, title, _ in timed]]
    rows = [[name, *[_cell(ratios[key][name]) for key, _, _ in timed]] for name in names]
    metrics: dict[str, Any] = {"routes_compared": len(names)}
    complete, over_routes, iqm_row, no_rl_row, hand_row = ["complete"], ["mean over routes"], ["IQM (95% CI)"], \
        ["routes faster than no RL"], ["routes faster than the faster hand-made planner"]
    hand_made = [ratios[key] for key in HAND_MADE if key in ratios]
    for key, _, _ in timed:
        mine = ratios[key]
        runs = [r for name in names for r in mine[name]]
        done = [r for r in runs if r is not None]
        complete.append(f"{len(done)}/{len(runs)}")
        route_means = [m for name in names if (m := _mean([r for r in mine[name] if r is not None])) is not None]
        mean_over_routes = _mean(route_means)
        over_routes.append(_text(mean_over_routes))
        point, low, high = stratified_interval([[math.inf if r is None else r for r in mine[name]] for name in names],
                                               seed=BOOTSTRAP_SEED)
        iqm_row.append(f"{_text(point)} ({_text(low)} to {_text(high)})")
        metrics[f"routes_{key}_complete"] = round(len(done) / len(runs), 4)
        metrics[f"routes_{key}_mean_ratio_to_bound"] = None if mean_over_routes is None else round(mean_over_routes, 4)
        metrics[f"routes_{key}_ratio_iqm"] = None if math.isinf(point) else round(point, 4)
        if key != NO_RL and NO_RL in ratios:
            count = _faster(mine, [ratios[NO_RL]], names)
            no_rl_row.append(f"{count}/{len(names)}")
            metrics[f"routes_{key}_faster_than_no_rl"] = count
        else:
            no_rl_row.append("")
        if key not in HAND_MADE and hand_made:
            count = _faster(mine, hand_made, names)
            hand_row.append(f"{count}/{len(names)}")
            metrics[f"routes_{key}_faster_than_hand_made"] = count
        else:
            hand_row.append("")
    kinds = list(dict.fromkeys(kind for _, kind in order))
    kind_rows = []
    for kind in kinds:
        members_of_kind = [name for name, k in order if k == kind]
        row = [f"mean, {kind}"]
        for key, _, _ in timed:
            means = [m for name in members_of_kind
                     if (m := _mean([r for r in ratios[key][name] if r is not None])) is not None]
            row.append(_text(_mean(means)))
        kind_rows.append(row)
    rows += [complete, over_routes, iqm_row, *kind_rows, no_rl_row, hand_row]
    return header, rows, metrics
