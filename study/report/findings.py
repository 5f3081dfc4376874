"""The thesis's qualitative findings, each checked against this study's runs by an interval: ``findings.md``.

The thesis states six findings in words (reference section 1). Each one here gets our figures, read from
the ablation records and the runs' diagonal times, and a verdict decided by an interval, never by a point
estimate (Agarwal et al. 2021; ``study.report.stats``):

* a claim that A is faster than B rests on the probability of improvement P(A faster than B) over the
  diagonal runs (each run a stratum, its seeds the samples) and its 95 % stratified bootstrap interval:
  *reproduced* when the whole interval lies above 0.5, *not reproduced* when it lies below 0.5, and
  **inconclusive** when it straddles 0.5;
* a claim about a margin (within 1.5 % of no RL) rests on the interval of the mean-time ratio: reproduced
  when its upper end is within the margin, not reproduced when its lower end is beyond it, else inconclusive;
* a claim about convergence (90 % at a periodic evaluation) is decided per seed: reproduced or not when
  every seed agrees, inconclusive when the seeds disagree.

A finding whose stages are not in the runs is *not measured*. Nothing is typed in by hand, so a rerun
with other params or more seeds rewrites the verdicts.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from study.report.stats import INTERVAL_LEVEL, STRATIFIED_RESAMPLES, probability_of_improvement, resample_strata

Record = dict[str, Any]
DiagonalTimes = Callable[[str, str, str], list[list[float | None]] | None]
"""``(variant, column, situation)`` -> one list per diagonal run (a stratum) of its time in ms on each seed
(None for a timeout); None when no stage of that column is in the runs. ``column`` is an approach or a
planner (``no_rl``)."""

CONVERGE_BUDGET_STEPS = 200_000  # the thesis: "the initial reward converges in under 200k steps"
CONVERGED_SUCCESS = 0.9
ANGLE_DESIGNS = ("angle_adjust_radius", "angle_none", "angle_full_path")
NO_RL_MARGIN = 0.015  # the thesis's control approach was within 1.5 % of no RL
TABLE_SITUATIONS = {1: ("angle_full_path", "right_angle"), 2: ("final", "right_angle"), 3: ("final", "opposite_angle")}
"""The design and diagonal situation of each of Tables 1-3."""
HEADER = ["thesis finding", "ours", "verdict"]
REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE = "reproduced", "not reproduced", "inconclusive"


def _record(records: list[Record], variant: str, approach: str, mode: str = "zero") -> Record | None:
    return next((r for r in records if (r["variant"], r["approach"], r["target_velocity"]) == (variant, approach, mode)
                 and r.get("best_evaluation_success") is not None), None)


def _steps(record: Record) -> str:
    return ", ".join("not reached" if s is None else f"{s}" for s in record["steps_to_converge"])


def _by_seeds(flags: Sequence[bool]) -> str:
    """Reproduced when every seed shows the claim, not reproduced when none does, inconclusive when they disagree."""
    if all(flags):
        return REPRODUCED
    if not any(flags):
        return NOT_REPRODUCED
    return f"{INCONCLUSIVE} (seeds disagree)"


def _scores(times: list[list[float | None]]) -> list[list[float]]:
    """Diagonal times as scores where higher is better: the negated time, a timeout below every time."""
    return [[-np.inf if t is None else -t for t in stratum] for stratum in times]


def faster(a: list[list[float | None]], b: list[list[float | None]], seed: int = 0) -> tuple[float, float, float]:
    """P(a run of A is faster than B's) over the strata, with its 95 % stratified bootstrap interval."""
    return probability_of_improvement(_scores(a), _scores(b), seed=seed)


def interval_verdict(low: float, high: float, threshold: float = 0.5) -> str:
    """Above ``threshold`` with the whole interval: reproduced; below it: not reproduced; straddling: inconclusive."""
    if low > threshold:
        return REPRODUCED
    if high < threshold:
        return NOT_REPRODUCED
    return INCONCLUSIVE


def _poi_text(point: float, low: float, high: float) -> str:
    return f"{point:.2f} ({low:.2f} to {high:.2f})"


def _initial(records: list[Record], diagonal: DiagonalTimes) -> tuple[str, str] | None:
    chosen = {a: _record(records, "initial", a) for a in ("control", "direct")}
    if None in chosen.values():
        return None
    ours = "; ".join(f"{a}: 90 % at {_steps(r)} steps" for a, r in chosen.items())
    return ours, _by_seeds([s is not None and s < CONVERGE_BUDGET_STEPS
                            for r in chosen.values() for s in r["steps_to_converge"]])


def _angle_none_control(records: list[Record], diagonal: DiagonalTimes) -> tuple[str, str] | None:
    record = _record(records, "angle_none", "control")
    if record is None:
        return None
    ours = (f"90 % at {_steps(record)} steps; best evaluation {record['best_evaluation_success']:.2f}, "
            f"common success {record['success_rate']:.2f}")
    return ours, _by_seeds([s is None for s in record["steps_to_converge"]])


def _full_path_best(records: list[Record], diagonal: DiagonalTimes) -> tuple[str, str] | None:
    parts, verdicts = [], []
    for approach in ("control", "direct"):
        times = {v: diagonal(v, approach, "right_angle") for v in ANGLE_DESIGNS}
        if any(t is None for t in times.values()):
            return None
        for other in ANGLE_DESIGNS[:2]:
            point, low, high = faster(times["angle_full_path"], times[other])
            verdicts.append(interval_verdict(low, high))
            parts.append(f"{approach}, over {other}: {_poi_text(point, low, high)}")
    ours = "P(angle_full_path faster on the diagonal), 95 % interval: " + "; ".join(parts)
    if NOT_REPRODUCED in verdicts:
        return ours, NOT_REPRODUCED
    return ours, REPRODUCED if set(verdicts) == {REPRODUCED} else INCONCLUSIVE


def _zero_not_moving(records: list[Record], diagonal: DiagonalTimes) -> tuple[str, str] | None:
    """Thesis 5.3, on its position-angle-velocity reward (``final``), whose termination needs the velocity."""
    parts, zero_ok, moving_ok = [], [], {}
    for approach in ("control", "direct"):
        zero, moving = _record(records, "final", approach), _record(records, "final", approach, "random")
        if zero is None or moving is None:
            return None
        parts.append(f"{approach}: zero {zero['best_evaluation_success']:.2f}, random "
                     f"{moving['best_evaluation_success']:.2f} (common success on the noisy targets "
                     f"{moving['success_rate']:.2f})")
        zero_ok += [best >= CONVERGED_SUCCESS for best in zero["best_evaluation_per_seed"]]
        moving_ok[approach] = [best >= CONVERGED_SUCCESS for best in moving["best_evaluation_per_seed"]]
    ours = "final, best evaluation (seed means): " + "; ".join(parts)
    zero_verdict = _by_seeds(zero_ok)
    if zero_verdict == NOT_REPRODUCED:
        return ours, f"{NOT_REPRODUCED} (target velocity zero does not converge)"
    if zero_verdict != REPRODUCED:
        return ours, f"{INCONCLUSIVE} (target velocity zero converges on some seeds only)"
    per_approach = {a: _by_seeds([not ok for ok in flags]) for a, flags in moving_ok.items()}
    if len(set(per_approach.values())) == 1:
        return ours, next(iter(per_approach.values()))
    if any(v.startswith(INCONCLUSIVE) for v in per_approach.values()):
        return ours, f"{INCONCLUSIVE} (seeds disagree)"
    return ours, "partly reproduced (" + ", ".join(a for a, v in per_approach.items() if v == REPRODUCED) + ")"


def _direct_beats_control(records: list[Record], diagonal: DiagonalTimes) -> tuple[str, str] | None:
    parts, verdicts = [], {}
    for n, (variant, situation) in TABLE_SITUATIONS.items():
        direct, control = diagonal(variant, "direct", situation), diagonal(variant, "control", situation)
        if direct is None or control is None:
            return None
        point, low, high = faster(direct, control)
        verdicts[n] = interval_verdict(low, high)
        parts.append(f"Table {n}: {_poi_text(point, low, high)}")
    ours = "P(single component faster than with control), 95 % interval: " + "; ".join(parts)
    values = set(verdicts.values())
    if len(values) == 1:
        return ours, values.pop()
    if INCONCLUSIVE in values:
        return ours, f"{INCONCLUSIVE} (Table " + ", ".join(str(n) for n, v in verdicts.items() if v == INCONCLUSIVE) + ")"
    return ours, "partly reproduced (Table " + ", ".join(str(n) for n, v in verdicts.items() if v == REPRODUCED) + ")"


def mean_ratio_interval(a: list[list[float | None]], b: list[list[float | None]], seed: int = 0,
                        resamples: int = STRATIFIED_RESAMPLES) -> tuple[float, float, float]:
    """mean(A's times) / mean(B's times) - 1 over every run, and its stratified bootstrap interval (each
    stratum's seeds resampled within it, A's and B's independently); a timeout makes a mean infinite."""
    strata_a = [np.asarray([np.inf if t is None else t for t in s], dtype=float) for s in a]
    strata_b = [np.asarray([np.inf if t is None else t for t in s], dtype=float) for s in b]
    point = float(np.concatenate(strata_a).mean() / np.concatenate(strata_b).mean() - 1.0)
    rng = np.random.default_rng(seed)
    tail = (1.0 - INTERVAL_LEVEL) / 2 * 100
    with np.errstate(invalid="ignore"):  # inf / inf and inf - inf where timeouts make both ends infinite
        ratios = (resample_strata(rng, strata_a, resamples).mean(axis=1)
                  / resample_strata(rng, strata_b, resamples).mean(axis=1) - 1.0)
        low, high = np.nan_to_num(np.percentile(ratios, [tail, 100 - tail]), nan=np.inf)
    return point, float(low), float(high)


def _against_no_rl(records: list[Record], diagonal: DiagonalTimes) -> tuple[str, str] | None:
    parts, direct_verdicts, control_verdicts = [], [], []
    for n in (2, 3):
        variant, situation = TABLE_SITUATIONS[n]
        no_rl, direct, control = (diagonal(variant, c, situation) for c in ("no_rl", "direct", "control"))
        if None in (no_rl, direct, control):
            return None
        point, low, high = faster(direct, no_rl)
        direct_verdicts.append(interval_verdict(low, high))
        ratio, r_low, r_high = mean_ratio_interval(control, no_rl)
        control_verdicts.append(REPRODUCED if r_high <= NO_RL_MARGIN else
                                NOT_REPRODUCED if r_low > NO_RL_MARGIN else INCONCLUSIVE)
        parts.append(f"Table {n}: P(single component faster than no RL) {_poi_text(point, low, high)}, with control "
                     f"{ratio:+.1%} ({r_low:+.1%} to {r_high:+.1%}) of no RL's mean")
    verdicts = set(direct_verdicts + control_verdicts)
    if NOT_REPRODUCED in verdicts:
        verdict = NOT_REPRODUCED
    else:
        verdict = REPRODUCED if verdicts == {REPRODUCED} else INCONCLUSIVE
    return "; ".join(parts), verdict


FINDINGS: list[tuple[str, Callable[[list[Record], DiagonalTimes], tuple[str, str] | None]]] = [
    ("the initial reward converges in under 200k steps", _initial),
    ("with no angle reward the control approach fails to converge", _angle_none_control),
    ("angle correction over the whole path is the best angle design (fastest on the diagonal)", _full_path_best),
    ("target velocity zero converges, non-zero does not (final reward, 90 % at the best evaluation)",
     _zero_not_moving),
    ("single component beats the control approach on time (Tables 1-3)", _direct_beats_control),
    ("single component is faster than no RL, with control within 1.5 % of it (Tables 2-3)", _against_no_rl),
]
NOTE = ("Each verdict is computed from this study's runs (study/report/findings.py) and decided by an interval, never "
        "by a point estimate. A claim that A is faster than B: the probability of improvement P(A faster than B) over "
        "the diagonal runs (each run a stratum, its seeds the samples; a timeout slower than any time) with its 95 % "
        "stratified bootstrap interval (10,000 resamples; Agarwal et al. 2021): reproduced when the interval lies "
        "above 0.5, not reproduced when below, inconclusive when it straddles 0.5. Within 1.5 % of no RL: the "
        "interval of the mean-time ratio, reproduced when its upper end is within 1.5 %, not reproduced when its "
        "lower end is beyond. Converged (a periodic evaluation at 90 % or more): decided per seed, inconclusive "
        "when the seeds disagree. Diagonal times under the common criterion. The last row is ours, not the "
        "thesis's: the learned planners (control and direct with the final reward, residual with its stages' design, "
        "named in the table titles) against the faster hand-made planner (the bang-bang follower or the "
        "best known planner) on the diagonal, the random targets at rest, the held-out routes and, with random "
        "target velocities, Table 4's pass-like runs against the follower; each setting by its probability of "
        "improvement, reproduced for an approach whose interval lies above 0.5 in every setting.")


def findings_rows(records: list[Record], diagonal: DiagonalTimes) -> list[list[str]]:
    """One row per thesis finding: the finding, our figures, the verdict ("not measured" without the stages)."""
    rows = []
    for finding, check in FINDINGS:
        result = check(records, diagonal)
        rows.append([finding, *(result if result is not None else ("stages not in the runs", "not measured"))])
    return rows


# ------------------------------------------------------------------ [planner]: learned against hand-made
HAND_MADE_FINDING = "a learned planner is faster than the best hand-made planner (ours, not the thesis's)"
PlannerTimes = dict[str, dict[str, list[list[float | None]]]]
"""``{setting: {planner: strata}}``: per setting (``diagonal right_angle``, ``random targets``, ``routes``,
``passes``, ...) and planner (``control``, ``direct`` for the learned ``final`` planners, ``residual`` for the
residual approach's, whatever its design;
``bangbang``, ``bestknown`` for the hand-made ones), one list per stratum (a run, target or route that every
planner drove) of its times in ms over seeds and repeats (None for a timeout)."""
HAND_MADE_PLANNERS = ("bangbang", "bestknown")
LEARNED_PLANNERS = ("control", "direct", "residual")


def _mean_time(strata: list[list[float | None]]) -> float:
    times = [np.inf if t is None else t for stratum in strata for t in stratum]
    return float(np.mean(times)) if times else np.inf


def hand_made_row(times: PlannerTimes) -> list[str]:
    """The [planner] issue's verdict: in each setting, P(a run of the learned planner is faster than the faster
    hand-made planner's, the one with the lower mean time there) with its interval. A learned approach is faster
    when its interval lies above 0.5 in every setting, and is not when it lies below 0.5 in one; the finding is
    reproduced when one approach is faster, not reproduced when every approach is not, else inconclusive."""
    settings = [s for s, planners in times.items()
                if any(p in planners for p in HAND_MADE_PLANNERS) and any(p in planners for p in LEARNED_PLANNERS)]
    if not settings:
        return [HAND_MADE_FINDING, "stages not in the runs", "not measured"]
    parts, per_approach = [], {}
    for setting in settings:
        planners = times[setting]
        hand = min((p for p in HAND_MADE_PLANNERS if p in planners), key=lambda p: _mean_time(planners[p]))
        cells = []
        for approach in LEARNED_PLANNERS:
            if approach not in planners:
                continue
            point, low, high = faster(planners[approach], planners[hand])
            per_approach.setdefault(approach, []).append(interval_verdict(low, high))
            cells.append(f"{approach} {_poi_text(point, low, high)}")
        parts.append(f"{setting}, over {hand}: " + ", ".join(cells))
    outcomes = {approach: (REPRODUCED if set(verdicts) == {REPRODUCED} else
                           NOT_REPRODUCED if NOT_REPRODUCED in verdicts else INCONCLUSIVE)
                for approach, verdicts in per_approach.items()}
    if REPRODUCED in outcomes.values():
        verdict = REPRODUCED + " (" + ", ".join(a for a, o in outcomes.items() if o == REPRODUCED) + ")"
    elif set(outcomes.values()) == {NOT_REPRODUCED}:
        verdict = NOT_REPRODUCED
    else:
        verdict = INCONCLUSIVE
    return [HAND_MADE_FINDING, "P(learned planner faster than the faster hand-made planner), 95 % interval: "
            + "; ".join(parts), verdict]
