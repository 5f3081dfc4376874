"""Trajectory logs: every evaluation episode of a stage in one MCAP file (``runs.mcap``).

Foxglove opens the file as it is: the field, the robot, its target and its path
are drawn from Foxglove's well-known schemas, and the numbers per step are a
JSON channel that its Plot panel reads. Topics, one set per run (a run's name
is ``diagonal/<situation>/<index>`` or ``random/<index>``):

============================  ======================  =================================
topic                         schema                  messages
============================  ======================  =================================
``/field``                    ``foxglove.SceneUpdate``  one: grass, lines, goals, walls
``/<run>/scene``              ``foxglove.SceneUpdate``  one at the run's start: target,
                                                        path, robot body (drawn in the
                                                        robot's frame, so it moves)
``/<run>/robot``              ``foxglove.FrameTransform`` per step, start included: the
                                                        robot's pose, frame ``field`` to
                                                        ``<run>/robot``
``/<run>/control_target``     ``foxglove.PoseInFrame``  per step, control approach only:
                                                        the control's intermediate target
``/<run>/state``              ``ssl_study.Step`` (JSON) per step, start included: time,
                                                        pose and velocity, command,
                                                        control target, target, reward
                                                        terms
============================  ======================  =================================

Time is simulated time in nanoseconds: run k starts a whole second after run
k - 1 ended (its start is the run's metadata ``start_ns``), so the runs follow
each other on Foxglove's timeline. Nothing in the file comes from the wall
clock; metadata keys are sorted and records follow the runs' order, so the same
episodes give the same bytes. Metadata: ``study`` (the stage's identity and the
hash of the params it reads; no git revision, which would change the bytes
with every commit) and one ``run`` record per run (identity, outcome).

:class:`LogWriter` writes (:class:`EpisodeLog` collects an episode step by step);
:func:`read_log` reads runs back as arrays; :func:`read_summary` reads the
metadata alone. A missing file raises ``study.errors.MissingInputError`` (a
FileNotFoundError), a damaged one :class:`LogError` (a
``study.errors.DamagedInputError``, so a ValueError), each naming it.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sim.entities import Command, Robot, Target
from sim.field import Field
from study.errors import DamagedInputError, MissingInputError

if TYPE_CHECKING:
    from typing_extensions import Self

FORMAT = "1"
MCAP_MAGIC = b"\x89MCAP0\r\n"
STEP_SCHEMA_NAME = "ssl_study.Step"
ROOT_FRAME = "field"
ROBOT_RADIUS_M = 0.09
RUN_GAP_NS = 1_000_000_000  # runs start on whole seconds, at least this far apart
ZSTD_LEVEL = 3  # zstd's default; 19 saves 12 % at five times the time
STEP_SCHEMA: dict[str, Any] = {
    "title": STEP_SCHEMA_NAME,
    "type": "object",
    "properties": {
        "time_ms": {"type": "number", "description": "simulated time since the run's start"},
        "robot": {"type": "object", "description": "pose and velocity, field frame (m, rad, m/s, rad/s)",
                  "properties": {k: {"type": "number"} for k in ("x", "y", "theta", "v_x", "v_y", "v_theta")}},
        "command": {"type": ["object", "null"], "description": "robot-frame command of the step (null at the start)",
                    "properties": {k: {"type": "number"} for k in ("v_x", "v_y", "omega")}},
        "control_target": {"type": ["object", "null"], "description": "the control's intermediate target",
                           "properties": {k: {"type": "number"} for k in ("x", "y", "theta", "v_x", "v_y")}},
        "target": {"type": "object", "properties": {k: {"type": "number"} for k in ("x", "y", "theta", "v_x", "v_y")}},
        "distance_m": {"type": "number", "description": "distance to the target"},
        "reward": {"type": "object", "description": "the reward's terms of the step (empty at the start)",
                   "additionalProperties": {"type": "number"}},
    },
}


class LogError(DamagedInputError):
    """A trajectory log that cannot be read (truncated, not MCAP, not ours), or has no such run."""


# ------------------------------------------------------------------ identity
def params_hash(config_dict: Mapping[str, Any]) -> str:
    """SHA-256 of the resolved params' canonical JSON (sorted keys, no spaces)."""
    canonical = json.dumps(config_dict, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(canonical.encode()).hexdigest()


# ------------------------------------------------------------------ collecting
@dataclass
class EpisodeLog:
    """One episode as run_episode saw it: the start, then per step the robot and the step's info.

    A step is one ``env.step``; its time is the environment's ``elapsed_ms``
    (so an action repeat, or a last step cut short, keeps exact times).
    """

    target: Target
    start: Robot
    times_ms: list[float] = field(default_factory=list)
    robots: list[Robot] = field(default_factory=list)
    commands: list[Command] = field(default_factory=list)
    control_targets: list[Target | None] = field(default_factory=list)
    rewards: list[dict[str, float]] = field(default_factory=list)

    def record(self, robot: Robot, info: Mapping[str, Any]) -> None:
        self.times_ms.append(float(info["elapsed_ms"]))
        self.robots.append(robot)
        self.commands.append(info["command"])
        self.control_targets.append(info.get("control_target"))
        self.rewards.append({k[7:]: float(v) for k, v in info.items() if k.startswith("reward_")})

    @property
    def steps(self) -> int:
        return len(self.robots)

    def route(self) -> np.ndarray:
        """x, y, theta per step, start included, (steps + 1, 3)."""
        return np.array([(r.x, r.y, r.theta) for r in (self.start, *self.robots)], dtype=np.float64)


# ------------------------------------------------------------------ writing
def _stamp(ns: int):
    from foxglove.messages import Timestamp

    return Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _yaw(theta: float):
    from foxglove.messages import Quaternion

    return Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2))


def _pose(x: float, y: float, theta: float, z: float = 0.0):
    from foxglove.messages import Pose, Vector3

    return Pose(position=Vector3(x=x, y=y, z=z), orientation=_yaw(theta))


def _color(r: float, g: float, b: float, a: float = 1.0):
    from foxglove.messages import Color

    return Color(r=r, g=g, b=b, a=a)


def _line(points: Iterable[tuple[float, float]], color, thickness: float = 0.02, loop: bool = False, z: float = 0.0):
    from foxglove.messages import LinePrimitive, LinePrimitiveLineType, Point3

    kind = LinePrimitiveLineType.LineLoop if loop else LinePrimitiveLineType.LineStrip
    return LinePrimitive(type=kind, thickness=thickness, color=color,
                         points=[Point3(x=x, y=y, z=z) for x, y in points])


def field_scene(fld: Field):
    """The field as a SceneUpdate: grass, lines, centre circle, penalty areas, goals, walls."""
    from foxglove.messages import CubePrimitive, SceneEntity, SceneUpdate, Vector3

    hl, hw = fld.half_length_m, fld.half_width_m
    white, grey = _color(0.92, 0.92, 0.92), _color(0.25, 0.25, 0.25)
    lines = [
        _line([(-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw)], white, loop=True),
        _line([(0.0, -hw), (0.0, hw)], white),
        _line([(0.5 * math.cos(a), 0.5 * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 64, endpoint=False)],
              white, loop=True),
        _line([(fld.wall_half_length_m * sx, fld.wall_half_width_m * sy) for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))],
              grey, thickness=0.05, loop=True),
    ]
    for side in (-1.0, 1.0):
        pw, depth = fld.penalty_width_m / 2, side * (hl - fld.penalty_depth_m)
        lines.append(_line([(side * hl, -pw), (depth, -pw), (depth, pw), (side * hl, pw)], white))
        gw, gx = fld.goal_width_m / 2, side * (hl + fld.goal_depth_m)
        lines.append(_line([(side * hl, gw), (gx, gw), (gx, -gw), (side * hl, -gw)], grey, thickness=0.04))
    grass = CubePrimitive(pose=_pose(0.0, 0.0, 0.0, -0.011),
                          size=Vector3(x=2 * fld.wall_half_length_m, y=2 * fld.wall_half_width_m, z=0.02),
                          color=_color(0.12, 0.43, 0.18))
    entity = SceneEntity(timestamp=_stamp(0), frame_id=ROOT_FRAME, id="field", cubes=[grass], lines=lines)
    return SceneUpdate(entities=[entity])


def _run_scene(name: str, episode: EpisodeLog, start_ns: int, duration_ns: int):
    from foxglove.messages import (
        ArrowPrimitive,
        CylinderPrimitive,
        Duration,
        SceneEntity,
        SceneUpdate,
        Vector3,
    )

    target = episode.target
    lifetime = Duration(sec=duration_ns // 1_000_000_000, nsec=duration_ns % 1_000_000_000)
    stamp = _stamp(start_ns)
    size = Vector3(x=2 * ROBOT_RADIUS_M, y=2 * ROBOT_RADIUS_M, z=0.01)
    target_entity = SceneEntity(
        timestamp=stamp, frame_id=ROOT_FRAME, id=f"{name}/target", lifetime=lifetime,
        cylinders=[CylinderPrimitive(pose=_pose(target.x, target.y, 0.0, 0.005), size=size,
                                     bottom_scale=1.0, top_scale=1.0, color=_color(1.0, 0.47, 0.0, 0.6))],
        arrows=[ArrowPrimitive(pose=_pose(target.x, target.y, target.theta, 0.02), shaft_length=0.18,
                               shaft_diameter=0.02, head_length=0.06, head_diameter=0.05, color=_color(0.86, 0.12, 0.12))],
    )
    path_entity = SceneEntity(timestamp=stamp, frame_id=ROOT_FRAME, id=f"{name}/path", lifetime=lifetime,
                              lines=[_line([(r.x, r.y) for r in (episode.start, *episode.robots)],
                                           _color(0.98, 0.24, 0.98), thickness=0.015, z=0.01)])
    robot_entity = SceneEntity(
        timestamp=stamp, frame_id=f"{name}/robot", id=f"{name}/robot", lifetime=lifetime, frame_locked=True,
        cylinders=[CylinderPrimitive(pose=_pose(0.0, 0.0, 0.0, 0.075),
                                     size=Vector3(x=2 * ROBOT_RADIUS_M, y=2 * ROBOT_RADIUS_M, z=0.15),
                                     bottom_scale=1.0, top_scale=1.0, color=_color(0.16, 0.35, 0.9))],
        arrows=[ArrowPrimitive(pose=_pose(0.0, 0.0, 0.0, 0.16), shaft_length=0.1, shaft_diameter=0.02,
                               head_length=0.05, head_diameter=0.05, color=_color(0.0, 0.0, 0.0))],
    )
    return SceneUpdate(entities=[target_entity, path_entity, robot_entity])


_TEMPLATES: dict[tuple[str, ...], str] = {}
_STATE = ('{"time_ms":%r,"robot":%s,"command":%s,"control_target":%s,"target":%s,"distance_m":%r,'
          '"reward":%s}')


def _json_object(names: tuple[str, ...], values: tuple[float, ...]) -> str:
    """``json.dumps`` of {name: value} without spaces, several times faster (floats print as repr, as json's do)."""
    template = _TEMPLATES.get(names)
    if template is None:
        template = _TEMPLATES[names] = "{" + ",".join(f"{json.dumps(n)}:%r" for n in names) + "}"
    return template % values


_ROBOT_KEYS = ("x", "y", "theta", "v_x", "v_y", "v_theta")
_TARGET_KEYS = ("x", "y", "theta", "v_x", "v_y")
_COMMAND_KEYS = ("v_x", "v_y", "omega")


class LogWriter:
    """Writes one stage's runs into one zstd-compressed MCAP file, a run at a time.

    ``identity`` (the stage: variant, approach, seed, params hash, ...) goes into the ``study`` metadata record and into every run's record.
    """

    def __init__(self, path: Path, identity: Mapping[str, Any], fld: Field) -> None:
        import foxglove
        from foxglove.channels import SceneUpdateChannel
        from foxglove.mcap import MCAPCompression, MCAPWriteOptions

        self.path = Path(path)
        self._identity = {"field": fld.name, **{str(k): _text(v) for k, v in identity.items()}}
        self._context = foxglove.Context()
        # One compression thread: multi-threaded zstd may frame its output differently.
        options = MCAPWriteOptions(compression=MCAPCompression.Zstd, compression_threads=0,
                                   compression_level=ZSTD_LEVEL, profile="")
        self._writer = foxglove.open_mcap(self.path, allow_overwrite=True, context=self._context,
                                          writer_options=options)
        self._next_ns = 0
        self._runs = 0
        SceneUpdateChannel("/field", context=self._context).log(field_scene(fld), log_time=0)

    def add_run(self, name: str, episode: EpisodeLog, outcome: Mapping[str, Any]) -> None:
        """Write one finished run; ``outcome`` (run index, seed, completed, time, ...) joins its metadata."""
        from foxglove import Channel, Schema
        from foxglove.channels import FrameTransformChannel, PoseInFrameChannel, SceneUpdateChannel
        from foxglove.messages import FrameTransform, PoseInFrame, Vector3

        context = self._context
        times_ms = (0.0, *episode.times_ms)
        offsets_ns = [round(t * 1_000_000) for t in times_ms]
        start_ns = self._next_ns
        duration_ns = offsets_ns[-1]
        SceneUpdateChannel(f"/{name}/scene", context=context).log(
            _run_scene(name, episode, start_ns, duration_ns + RUN_GAP_NS // 2), log_time=start_ns)
        poses = FrameTransformChannel(f"/{name}/robot", context=context)
        schema = Schema(name=STEP_SCHEMA_NAME, encoding="jsonschema",
                        data=json.dumps(STEP_SCHEMA, sort_keys=True).encode())
        states = Channel(f"/{name}/state", schema=schema, message_encoding="json", context=context)
        controls = (PoseInFrameChannel(f"/{name}/control_target", context=context)
                    if any(c is not None for c in episode.control_targets) else None)
        target = episode.target
        target_json = _json_object(_TARGET_KEYS, tuple(map(float, (target.x, target.y, target.theta, target.v_x,
                                                                   target.v_y))))
        child = f"{name}/robot"
        rows = zip((episode.start, *episode.robots), (None, *episode.commands),
                   (None, *episode.control_targets), ({}, *episode.rewards))
        for time_ms, offset_ns, (robot, command, control, terms) in zip(times_ms, offsets_ns, rows):
            log_ns = start_ns + offset_ns
            stamp = _stamp(log_ns)
            poses.log(FrameTransform(timestamp=stamp, parent_frame_id=ROOT_FRAME, child_frame_id=child,
                                     translation=Vector3(x=robot.x, y=robot.y, z=0.0), rotation=_yaw(robot.theta)),
                      log_time=log_ns)
            if controls is not None and control is not None:
                controls.log(PoseInFrame(timestamp=stamp, frame_id=ROOT_FRAME,
                                         pose=_pose(control.x, control.y, control.theta)), log_time=log_ns)
            robot_values = tuple(map(float, robot[2:8]))
            command_values = () if command is None else tuple(map(float, command))
            control_values = () if control is None else tuple(map(float, control))  # x, y, theta, v_x, v_y
            distance = math.hypot(target.x - robot.x, target.y - robot.y)
            if not math.isfinite(sum(robot_values) + sum(command_values) + sum(control_values)
                                 + sum(terms.values()) + distance):
                raise ValueError(f"run {name}: a number at {time_ms} ms is not finite and JSON cannot hold it")
            state = _STATE % (
                time_ms,
                _json_object(_ROBOT_KEYS, robot_values),
                _json_object(_COMMAND_KEYS, command_values) if command is not None else "null",
                _json_object(_TARGET_KEYS, control_values) if control is not None else "null",
                target_json,
                distance,
                _json_object(tuple(terms), tuple(terms.values())),
            )
            states.log(state.encode(), log_time=log_ns)
        for channel in (poses, states, controls):
            if channel is not None:
                channel.close()
        metadata = {**self._identity, **{str(k): _text(v) for k, v in outcome.items()},
                    "name": name, "start_ns": str(start_ns), "steps": str(episode.steps),
                    "duration_ms": _text(times_ms[-1])}
        self._writer.write_metadata("run", dict(sorted(metadata.items())))
        self._runs += 1
        end_ns = start_ns + duration_ns + RUN_GAP_NS
        self._next_ns = -(-end_ns // 1_000_000_000) * 1_000_000_000

    def close(self) -> None:
        study = {**self._identity, "format": FORMAT, "runs": str(self._runs)}
        self._writer.write_metadata("study", dict(sorted(study.items())))
        self._writer.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self.close()
        else:  # the file is being thrown away (atomic.replacing deletes it); just release it
            self._writer.close()


def _text(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


# ------------------------------------------------------------------ reading
@dataclass
class RunTrace:
    """One run read back: per-step arrays (start included) and its metadata."""

    name: str
    metadata: dict[str, str]
    time_ms: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    v_x: np.ndarray
    v_y: np.ndarray
    v_theta: np.ndarray
    command: np.ndarray
    """(n, 3) v_x, v_y, omega in the robot frame; NaN at the start."""
    control_target: np.ndarray
    """(n, 5) x, y, theta, v_x, v_y; NaN where there is none."""
    target: np.ndarray
    """(n, 5) x, y, theta, v_x, v_y."""
    reward: dict[str, np.ndarray]
    """each term per step; NaN at the start."""

    @property
    def completed(self) -> bool:
        return self.metadata.get("completed") == "true"


@dataclass
class Log:
    path: Path
    study: dict[str, str]
    runs: dict[str, dict[str, str]]
    """every run's metadata, by name, in the file's order."""
    traces: dict[str, RunTrace]
    """the runs read as arrays (those asked for)."""


def _damaged(path: Path, error: Exception | str) -> LogError:
    return LogError(f"{path} is not a readable trajectory log ({error}); rerun the evaluation stage that writes it")


def read_summary(path: Path) -> Log:
    """The metadata alone: the stage's identity and every run's outcome, no messages decoded."""
    return read_log(path, runs=())


def read_log(path: Path, runs: Iterable[str] | None = None) -> Log:
    """Read ``path``; ``runs`` names the runs to read as arrays (default all, ``()`` none)."""
    from mcap.reader import make_reader

    path = Path(path)
    if not path.is_file():
        raise MissingInputError(f"{path} not found; run the evaluation stage that writes it")
    try:
        with path.open("rb") as handle:
            if handle.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                raise _damaged(path, "it does not start as an MCAP file does")
            handle.seek(-len(MCAP_MAGIC), 2)
            if handle.tell() < len(MCAP_MAGIC) or handle.read() != MCAP_MAGIC:
                raise _damaged(path, "it does not end as an MCAP file does: truncated")
            handle.seek(0)
            reader = make_reader(handle)
            if reader.get_summary() is None:
                raise _damaged(path, "no summary section: the file is truncated")
            study: dict[str, str] = {}
            meta: dict[str, dict[str, str]] = {}
            for record in reader.iter_metadata():
                if record.name == "study":
                    study = dict(record.metadata)
                elif record.name == "run":
                    meta[record.metadata["name"]] = dict(record.metadata)
            if study.get("format") != FORMAT:
                raise _damaged(path, f"no study metadata of format {FORMAT}")
            wanted = list(meta) if runs is None else list(runs)
            unknown = [name for name in wanted if name not in meta]
            if unknown:
                raise LogError(f"{path} has no run {unknown[0]!r}; its runs: {', '.join(meta) or 'none'}")
            traces = {}
            if wanted:
                rows: dict[str, list[dict]] = {name: [] for name in wanted}
                topics = {f"/{name}/state": name for name in wanted}
                for _, channel, message in reader.iter_messages(topics=list(topics), log_time_order=False):
                    rows[topics[channel.topic]].append(json.loads(message.data))
                traces = {name: _trace(name, meta[name], rows[name]) for name in wanted}
    except LogError:
        raise
    except Exception as error:  # noqa: BLE001 - mcap, struct, zstd, EOF, JSON: a damaged file raises any of them
        raise _damaged(path, f"{type(error).__name__}: {error}") from None
    return Log(path, study, meta, traces)


def _trace(name: str, metadata: dict[str, str], rows: list[dict]) -> RunTrace:
    rows.sort(key=lambda row: row["time_ms"])
    if len(rows) != int(metadata["steps"]) + 1:
        raise ValueError(f"run {name} has {len(rows)} states, its metadata says {int(metadata['steps']) + 1}")
    nan3, nan5 = [math.nan] * 3, [math.nan] * 5

    def column(key: str) -> np.ndarray:
        return np.array([row["robot"][key] for row in rows], dtype=np.float64)

    terms = sorted({term for row in rows for term in row["reward"]})
    return RunTrace(
        name=name,
        metadata=metadata,
        time_ms=np.array([row["time_ms"] for row in rows], dtype=np.float64),
        x=column("x"), y=column("y"), theta=column("theta"),
        v_x=column("v_x"), v_y=column("v_y"), v_theta=column("v_theta"),
        command=np.array([nan3 if row["command"] is None else [row["command"][k] for k in _COMMAND_KEYS]
                          for row in rows], dtype=np.float64).reshape(-1, 3),
        control_target=np.array([nan5 if row["control_target"] is None else
                                 [row["control_target"][k] for k in _TARGET_KEYS] for row in rows],
                                dtype=np.float64).reshape(-1, 5),
        target=np.array([[row["target"][k] for k in _TARGET_KEYS] for row in rows], dtype=np.float64).reshape(-1, 5),
        reward={term: np.array([row["reward"].get(term, math.nan) for row in rows], dtype=np.float64)
                for term in terms},
    )
