"""``study replay FILE``: a trajectory log's summary, and one run drawn to PNG or an animated GIF.

Reads only the log (``study.scoring.logs``): no model, no simulator run. The drawing is
``sim.render.draw_frame``'s: the field, the robot at the run's last step (or at
each frame of the GIF), its path so far, the target and, for the control
approach, the control's intermediate target. The ball is not logged and is not
drawn.

Bad input raises a ``study.errors.StudyError`` naming it: a missing log
(``MissingInputError``), a damaged one or an unknown run (``logs.LogError``),
an output path that cannot be written.
"""

from __future__ import annotations

import math
from pathlib import Path

from sim.entities import Ball, Frame, Robot, Target
from sim.field import get_field
from study import atomic
from study.scoring import logs
from study.errors import StudyError

GIF_MAX_FRAMES = 150
GIF_PIXELS_PER_M = 60.0
OFF_IMAGE_BALL = Ball(1e6, 1e6)  # the log holds no ball; draw_frame always draws one, so put it out of sight


def summary_lines(log: logs.Log) -> list[str]:
    """What ``study replay`` prints: the stage's identity, one line per run, totals per kind."""
    study = log.study
    seed = study.get("seed") or "-"
    lines = [
        (f"{log.path}: stage {study.get('stage', '?')} (variant {study.get('variant', '?')}, approach "
         f"{study.get('approach', '?')}, target velocity {study.get('target_velocity', '?')}, seed {seed}, policy "
         f"{study.get('policy', '?')}, profile {study.get('profile', '?')})"),
        (f"params sha256 {study.get('params_sha256', '?')}, "
         f"{len(log.runs)} runs"),
        f"{'run':<28} {'outcome':<9} {'time (ms)':>10} {'steps':>6} {'path (m)':>9}",
    ]
    groups: dict[str, list[dict[str, str]]] = {}
    for name, run in log.runs.items():
        done = run.get("completed") == "true"
        time_ms = f"{float(run['time_ms']):.1f}" if done and run.get("time_ms") else "-"
        lines.append(f"{name:<28} {'complete' if done else 'timeout':<9} {time_ms:>10} {run.get('steps', '?'):>6} "
                     f"{run.get('path_length_m', '?'):>9}")
        groups.setdefault(name.rsplit("/", 1)[0], []).append(run)
    for group, runs in groups.items():
        times = [float(r["time_ms"]) for r in runs if r.get("completed") == "true" and r.get("time_ms")]
        mean = f", mean {sum(times) / len(times):.1f} ms" if times else ""
        word = "success" if group == "random" else "complete"
        lines.append(f"{group}: {len(times)}/{len(runs)} {word}{mean}")
    return lines


def _frame(trace: logs.RunTrace, step: int) -> Frame:
    robot = Robot(0, False, float(trace.x[step]), float(trace.y[step]), float(trace.theta[step]),
                  float(trace.v_x[step]), float(trace.v_y[step]), float(trace.v_theta[step]))
    return Frame(float(trace.time_ms[step]) / 1000.0, OFF_IMAGE_BALL, (robot,))


def _target(values) -> Target | None:
    return None if any(math.isnan(v) for v in values) else Target(*(float(v) for v in values[:3]),
                                                                 float(values[3]), float(values[4]))


def _image(field_name: str, trace: logs.RunTrace, step: int, pixels_per_m: float):
    from PIL import Image

    from sim.render import draw_frame

    image = draw_frame(get_field(field_name), _frame(trace, step), _target(trace.target[step]),
                       pixels_per_m=pixels_per_m, trail=list(zip(trace.x[: step + 1], trace.y[: step + 1])),
                       control_target=_target(trace.control_target[step]))
    return Image.fromarray(image)


def render_png(log: logs.Log, name: str, out: Path) -> Path:
    """The run's whole path and its last step."""
    trace = log.traces[name]
    with atomic.replacing(out) as temporary:
        _image(log.study.get("field", "hardware"), trace, len(trace.x) - 1, 100.0).save(temporary, format="PNG")
    return out


def render_gif(log: logs.Log, name: str, out: Path) -> Path:
    """The run animated in simulated real time, at most GIF_MAX_FRAMES frames (the last step included)."""
    trace = log.traces[name]
    steps = len(trace.x)
    every = max(1, math.ceil(steps / GIF_MAX_FRAMES))
    indices = list(range(0, steps, every))
    if indices[-1] != steps - 1:
        indices.append(steps - 1)
    step_ms = float(trace.time_ms[-1]) / (steps - 1) if steps > 1 else 25.0
    field_name = log.study.get("field", "hardware")
    frames = [_image(field_name, trace, i, GIF_PIXELS_PER_M) for i in indices]
    with atomic.replacing(out) as temporary:
        frames[0].save(temporary, format="GIF", save_all=True, append_images=frames[1:],
                       duration=max(20, round(every * step_ms)), loop=0)
    return out


def _check_output(flag: str, out: Path) -> None:
    if out.is_dir():
        raise StudyError(f"{flag} {out} is a directory; name the file to write, e.g. {out / 'run'}.{flag[2:]}")
    parent = next((p for p in out.parents if p.exists()), None)
    if parent is not None and not parent.is_dir():
        raise StudyError(f"{flag} {out}: {parent} is a file, not a directory; choose another path")


def replay(path: Path, run: str | None = None, png: Path | None = None, gif: Path | None = None) -> list[str]:
    """Print-ready lines: the summary, then what was drawn. ``run`` defaults to the file's first run."""
    for flag, out in (("--png", png), ("--gif", gif)):
        if out is not None:
            _check_output(flag, out)
    summary = logs.read_summary(path)
    try:
        lines = summary_lines(summary)
    except (KeyError, ValueError) as error:  # run metadata that is not what LogWriter writes
        raise logs.LogError(f"{path} has damaged run metadata ({type(error).__name__}: {error}); "
                            f"rerun the evaluation stage that writes it") from None
    if png is None and gif is None:
        return lines
    name = run if run is not None else next(iter(summary.runs), None)
    if name is None:
        raise logs.LogError(f"{path} holds no runs to draw")
    log = logs.read_log(path, runs=[name])
    for out, render in ((png, render_png), (gif, render_gif)):
        if out is not None:
            render(log, name, out)
            lines.append(f"drew {name} to {out}")
    return lines
