"""The thesis's qualitative findings, each checked against this study's runs: ``findings.md``.

The thesis states six findings in words (reference section 1). Each one here
gets our figures, read from the ablation records and the table means that
``study.report.tables`` computes, and a verdict: reproduced, not reproduced, or not
measured (a stage the finding needs is not in the runs). Nothing is typed in
by hand, so a rerun with other params rewrites the verdicts.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

Record = dict[str, Any]
CONVERGE_BUDGET_STEPS = 200_000  # the thesis: "the initial reward converges in under 200k steps"
ANGLE_DESIGNS = ("angle_adjust_radius", "angle_none", "angle_full_path")
NO_RL_MARGIN = 0.015  # the thesis's control approach was within 1.5 % of no RL
HEADER = ["thesis finding", "ours", "verdict"]


def _record(records: list[Record], variant: str, approach: str, mode: str = "zero") -> Record | None:
    return next((r for r in records if (r["variant"], r["approach"], r["target_velocity"]) == (variant, approach, mode)
                 and r.get("best_evaluation_success") is not None), None)


def _steps(record: Record) -> str:
    return ", ".join("not reached" if s is None else f"{s}" for s in record["steps_to_converge"])


def _verdict(holds: bool) -> str:
    return "reproduced" if holds else "not reproduced"


def _initial(records: list[Record], metrics: dict[str, Any]) -> tuple[str, str] | None:
    chosen = {a: _record(records, "initial", a) for a in ("control", "direct")}
    if None in chosen.values():
        return None
    ours = "; ".join(f"{a}: 90 % at {_steps(r)} steps" for a, r in chosen.items())
    holds = all(s is not None and s < CONVERGE_BUDGET_STEPS for r in chosen.values() for s in r["steps_to_converge"])
    return ours, _verdict(holds)


def _angle_none_control(records: list[Record], metrics: dict[str, Any]) -> tuple[str, str] | None:
    record = _record(records, "angle_none", "control")
    if record is None:
        return None
    ours = (f"90 % at {_steps(record)} steps; best evaluation {record['best_evaluation_success']:.2f}, "
            f"common success {record['success_rate']:.2f}")
    return ours, _verdict(all(s is None for s in record["steps_to_converge"]))


def _full_path_best(records: list[Record], metrics: dict[str, Any]) -> tuple[str, str] | None:
    parts, holds = [], True
    for approach in ("control", "direct"):
        chosen = {v: _record(records, v, approach) for v in ANGLE_DESIGNS}
        if None in chosen.values():
            return None
        times = {v: r["diagonal_mean_ms"] for v, r in chosen.items()}
        known = {v: t for v, t in times.items() if t is not None}
        holds = holds and bool(known) and min(known, key=known.get) == "angle_full_path"
        parts.append(f"{approach}: " + ", ".join(f"{v} {'-' if t is None else f'{t:.0f}'}" for v, t in times.items()))
    return "diagonal ms, " + "; ".join(parts), _verdict(holds)


def _zero_not_moving(records: list[Record], metrics: dict[str, Any]) -> tuple[str, str] | None:
    """Thesis 5.3, on its position-angle-velocity reward (``final``), whose termination needs the velocity."""
    parts, zero_ok, moving_ok = [], [], []
    for approach in ("control", "direct"):
        zero, moving = _record(records, "final", approach), _record(records, "final", approach, "random")
        if zero is None or moving is None:
            return None
        parts.append(f"{approach}: zero {zero['best_evaluation_success']:.2f}, random "
                     f"{moving['best_evaluation_success']:.2f} (common success on the noisy targets "
                     f"{moving['success_rate']:.2f})")
        zero_ok.append(zero["best_evaluation_success"] >= 0.9)
        moving_ok.append(moving["best_evaluation_success"] >= 0.9)
    ours = "final, best evaluation (seed means): " + "; ".join(parts)
    if not all(zero_ok):
        return ours, "not reproduced (target velocity zero does not converge)"
    if any(moving_ok):
        return ours, "not reproduced" if all(moving_ok) else "partly reproduced"
    return ours, "reproduced"


def _table_means(metrics: dict[str, Any], column: str) -> list[float | None]:
    return [metrics.get(f"table{n}_{column}_mean_ms") for n in (1, 2, 3)]


def _direct_beats_control(records: list[Record], metrics: dict[str, Any]) -> tuple[str, str] | None:
    direct, control = _table_means(metrics, "direct"), _table_means(metrics, "control")
    if None in direct or None in control:
        return None
    ours = "; ".join(f"Table {n}: single component {d:.1f}, with control {c:.1f} ms"
                     for n, d, c in zip((1, 2, 3), direct, control, strict=True))
    holds = [n for n, d, c in zip((1, 2, 3), direct, control, strict=True) if d < c]
    if 0 < len(holds) < 3:
        return ours, "partly reproduced (Table " + ", ".join(map(str, holds)) + ")"
    return ours, _verdict(len(holds) == 3)


def _against_no_rl(records: list[Record], metrics: dict[str, Any]) -> tuple[str, str] | None:
    parts, direct_faster, control_within = [], True, True
    for n in (2, 3):
        no_rl, direct, control = (metrics.get(f"table{n}_{c}_mean_ms") for c in ("no_rl", "direct", "control"))
        if None in (no_rl, direct, control):
            return None
        parts.append(f"Table {n}: no RL {no_rl:.1f}, single component {direct:.1f} ({direct / no_rl - 1:+.1%}), "
                     f"with control {control:.1f} ({control / no_rl - 1:+.1%})")
        direct_faster = direct_faster and direct < no_rl
        control_within = control_within and control <= no_rl * (1 + NO_RL_MARGIN)
    return "; ".join(parts), _verdict(direct_faster and control_within)


FINDINGS: list[tuple[str, Callable[[list[Record], dict[str, Any]], tuple[str, str] | None]]] = [
    ("the initial reward converges in under 200k steps", _initial),
    ("with no angle reward the control approach fails to converge", _angle_none_control),
    ("angle correction over the whole path is the best angle design (fastest on the diagonal)", _full_path_best),
    ("target velocity zero converges, non-zero does not (final reward, 90 % at the best evaluation)",
     _zero_not_moving),
    ("single component beats the control approach on time (Tables 1-3)", _direct_beats_control),
    ("single component is faster than no RL, with control within 1.5 % of it (Tables 2-3)", _against_no_rl),
]
NOTE = ("Each verdict is computed from this study's runs (study/report/findings.py): converged means a periodic evaluation "
        "at 90 % or more; times are the all-seed means of Tables 1-3 and the ablation table's diagonal means "
        "(angle right from the start), under the common criterion.")


def findings_rows(records: list[Record], metrics: dict[str, Any]) -> list[list[str]]:
    """One row per thesis finding: the finding, our figures, the verdict ("not measured" without the stages)."""
    rows = []
    for finding, check in FINDINGS:
        result = check(records, metrics)
        rows.append([finding, *(result if result is not None else ("stages not in the runs", "not measured"))])
    return rows
