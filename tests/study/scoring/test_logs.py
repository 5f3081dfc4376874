"""Trajectory logs (study.scoring.logs): written, read back, deterministic, damaged files named; study replay."""

import dataclasses
import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from sim.entities import Ball, Frame, Robot, Target
from study.scoring import logs
from study.cli import main
from study.config import load
from study.scoring.evaluate import evaluate_baseline, log_identity, no_rl_policy, run_episode
from study.stage import Stage, make_env

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def config():
    return load(ROOT / "params.yaml", "smoke")


@pytest.fixture(scope="module")
def episodes(config):
    """A control-approach diagonal run with the control alone and a direct-approach random-target run."""
    control = make_env(config, Stage("final", "control", "zero", 0), 60)
    start = Frame(0.0, Ball(0.0, 1.5), (Robot(0, False, -2.9, -1.9, 0.0),))
    first = run_episode(control, no_rl_policy, {"seed": 1, "options": {"frame": start, "target": Target(2.9, 1.9, 0.0)}})
    direct = make_env(config, Stage("final", "direct", "zero", 0), 40)
    rng = np.random.default_rng(0)
    second = run_episode(direct, lambda observation, env: rng.uniform(-1, 1, 3).astype(np.float32), {"seed": 2})
    return [("diagonal/right_angle/0", *first), ("random/0", *second)]


def write(path, config, episodes):
    label = {"variant": "final", "approach": "control", "target_velocity": "zero", "seed": 0,
             "name": "final-control-zero-0", "policy": "learned", "algorithm": "ddpg"}
    with logs.LogWriter(path, log_identity(config, label, "evaluate"), make_env(config, Stage("final", "control", "zero", 0)).field) as log:
        for index, (name, record, episode) in enumerate(episodes):
            log.add_run(name, episode, {"run": index, **record})
    return path


def test_read_back_gives_the_episode_exactly(tmp_path, config, episodes):
    log = logs.read_log(write(tmp_path / "runs.mcap", config, episodes))
    assert list(log.runs) == ["diagonal/right_angle/0", "random/0"]
    assert log.study["variant"] == "final" and log.study["runs"] == "2" and log.study["field"] == "hardware"
    assert log.study["params_sha256"] == logs.params_hash(config.stage_params("evaluate", "final"))
    assert "git_revision" not in log.study  # the bytes are a function of the stage's inputs alone
    for name, record, episode in episodes:
        trace, robots = log.traces[name], (episode.start, *episode.robots)
        assert len(trace.x) == episode.steps + 1 == record["steps"] + 1
        assert trace.metadata["completed"] == ("true" if record["completed"] else "false")
        assert trace.metadata["seed"] == "0" and trace.metadata["stage"] == "final-control-zero-0"
        for key in ("x", "y", "theta", "v_x", "v_y", "v_theta"):
            assert np.array_equal(getattr(trace, key), [getattr(r, key) for r in robots])
        np.testing.assert_array_equal(trace.time_ms, [0.0, *episode.times_ms])
        tick_ms = 25.0 * config.env.action_repeat  # one logged step is one action, held this long
        assert (episode.steps - 1) * tick_ms < trace.time_ms[-1] <= episode.steps * tick_ms
        assert np.isnan(trace.command[0]).all()
        np.testing.assert_array_equal(trace.command[1:], np.array(episode.commands))
        np.testing.assert_array_equal(trace.target[-1], [episode.target.x, episode.target.y, episode.target.theta,
                                                         episode.target.v_x, episode.target.v_y])
        assert sorted(trace.reward) == ["angle", "distance", "terminal", "velocity"]
        np.testing.assert_array_equal(trace.reward["distance"][1:], [r["distance"] for r in episode.rewards])
    control, direct = log.traces["diagonal/right_angle/0"], log.traces["random/0"]
    assert not np.isnan(control.control_target[1:]).any()
    assert np.isnan(direct.control_target).all()


def test_foxglove_schemas_and_message_counts(tmp_path, config, episodes):
    path = write(tmp_path / "runs.mcap", config, episodes)
    with path.open("rb") as handle:
        reader = make_reader(handle)
        summary = reader.get_summary()
        counts = Counter()
        schemas = {}
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] += 1
            schemas[channel.topic] = (schema.name, schema.encoding, channel.message_encoding)
            assert message.publish_time == message.log_time
        chunks = {chunk.compression for chunk in summary.chunk_indexes}
    assert chunks == {"zstd"}
    assert schemas["/field"] == ("foxglove.SceneUpdate", "protobuf", "protobuf")
    (name, _, control), (other, _, direct) = episodes
    assert schemas[f"/{name}/scene"][0] == "foxglove.SceneUpdate"
    assert schemas[f"/{name}/robot"][0] == "foxglove.FrameTransform"
    assert schemas[f"/{name}/control_target"][0] == "foxglove.PoseInFrame"
    assert schemas[f"/{name}/state"] == ("ssl_study.Step", "jsonschema", "json")
    assert counts == {
        "/field": 1,
        f"/{name}/scene": 1, f"/{name}/robot": control.steps + 1, f"/{name}/state": control.steps + 1,
        f"/{name}/control_target": control.steps,
        f"/{other}/scene": 1, f"/{other}/robot": direct.steps + 1, f"/{other}/state": direct.steps + 1,
    }


def test_runs_follow_each_other_on_simulated_time(tmp_path, config, episodes):
    path = write(tmp_path / "runs.mcap", config, episodes)
    log = logs.read_summary(path)
    first, second = (int(run["start_ns"]) for run in log.runs.values())
    assert first == 0
    assert second >= episodes[0][2].times_ms[-1] * 1_000_000 + logs.RUN_GAP_NS and second % 1_000_000_000 == 0
    with path.open("rb") as handle:
        times = [message.log_time for _, _, message in make_reader(handle).iter_messages()]
    assert max(times) == second + round(episodes[1][2].times_ms[-1] * 1_000_000)  # simulated ns, no wall clock


def test_the_same_episodes_give_the_same_bytes(tmp_path, config, episodes):
    assert write(tmp_path / "a.mcap", config, episodes).read_bytes() == write(tmp_path / "b.mcap", config, episodes).read_bytes()


@pytest.mark.parametrize("damage", ["truncated", "garbage", "empty", "middle"])
def test_a_damaged_log_is_a_value_error_naming_the_file(tmp_path, config, episodes, damage):
    data = write(tmp_path / "good.mcap", config, episodes).read_bytes()
    bad = tmp_path / "bad.mcap"
    bad.write_bytes({"truncated": data[: len(data) // 2], "garbage": b"not an mcap file at all",
                     "empty": b"", "middle": data[:200] + bytes(len(data) - 400) + data[-200:]}[damage])
    with pytest.raises(logs.LogError, match="bad.mcap") as caught:
        logs.read_log(bad)
    assert isinstance(caught.value, ValueError)


def test_unknown_run_and_missing_file(tmp_path, config, episodes):
    path = write(tmp_path / "runs.mcap", config, episodes)
    with pytest.raises(logs.LogError, match="no run 'diagonal/right_angle/9'"):
        logs.read_log(path, ["diagonal/right_angle/9"])
    with pytest.raises(FileNotFoundError, match="nowhere.mcap not found"):
        logs.read_log(tmp_path / "nowhere.mcap")


def test_params_hash_is_canonical(config):
    as_dict = config.to_dict()
    assert logs.params_hash(as_dict) == logs.params_hash(dict(reversed(list(as_dict.items()))))
    assert logs.params_hash(as_dict) != logs.params_hash({**as_dict, "profile": "other"})
    assert len(logs.params_hash(as_dict)) == 64


@pytest.fixture(scope="module")
def smoke_log(tmp_path_factory, config):
    out = tmp_path_factory.mktemp("baseline")
    evaluate_baseline(config, out)
    return out / "runs.mcap"


def test_a_param_the_stage_does_not_read_leaves_its_outputs_byte_identical(smoke_log, config, tmp_path):
    """The baseline reads no train.* key (dvc.yaml does not list one): changing one changes none of its bytes."""
    other = dataclasses.replace(config, train=dataclasses.replace(config.train, gamma=0.5))
    evaluate_baseline(other, tmp_path)
    for name in ("runs.mcap", "eval.json"):
        assert (tmp_path / name).read_bytes() == (smoke_log.parent / name).read_bytes(), name


def test_baseline_writes_every_run(smoke_log, config):
    log = logs.read_log(smoke_log)
    evaluate = config.evaluate
    from study.scoring.routes import KINDS, ROUTES_PER_KIND

    routes = len(KINDS) * ROUTES_PER_KIND * evaluate.route_runs
    assert len(log.runs) == 2 * evaluate.diagonal_runs + evaluate.random_targets + routes
    assert sum(name.startswith("route/held_out/") for name in log.runs) == routes
    assert log.study["stage"] == "baseline" and log.study["policy"] == "no_rl"
    route = log.traces["diagonal/right_angle/0"]
    assert route.completed and math.hypot(route.x[-1] - 2.9, route.y[-1] - 1.9) <= 0.1
    assert not list(smoke_log.parent.glob(".runs.mcap*"))  # the atomic write left no temporary file


def test_replay_prints_the_summary_and_draws(smoke_log, tmp_path, capsys):
    png, gif = tmp_path / "run.png", tmp_path / "run.gif"
    argv = ["replay", str(smoke_log), "--run", "diagonal/opposite_angle/1", "--png", str(png), "--gif", str(gif)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "stage baseline" in out and "diagonal/right_angle: 2/2 complete, mean" in out
    assert "random: 3/3 success" in out and f"drew diagonal/opposite_angle/1 to {png}" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert gif.read_bytes()[:6] == b"GIF89a"


def test_replay_of_a_damaged_log_exits_2(tmp_path, capsys):
    bad = tmp_path / "broken.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + bytes(100))
    assert main(["replay", str(bad)]) == 2
    assert f"{bad} is not a readable trajectory log" in capsys.readouterr().err


def test_poses_decode_with_the_files_own_protobuf_schemas(tmp_path, config, episodes):
    """What Foxglove does: decode FrameTransform and PoseInFrame from the FileDescriptorSets in the file."""
    from mcap_protobuf.decoder import DecoderFactory

    path = write(tmp_path / "runs.mcap", config, episodes)
    name, _, episode = episodes[0]
    with path.open("rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        poses = [m.decoded_message for m in reader.iter_decoded_messages(topics=[f"/{name}/robot"])]
        handle.seek(0)
        controls = [m.decoded_message for m in reader.iter_decoded_messages(topics=[f"/{name}/control_target"])]
    robots = (episode.start, *episode.robots)
    assert [p.translation.x for p in poses] == [r.x for r in robots]
    assert [p.child_frame_id for p in poses[:1]] == [f"{name}/robot"] and poses[0].parent_frame_id == "field"
    last = poses[-1].rotation
    assert math.atan2(2 * last.w * last.z, 1 - 2 * last.z**2) == pytest.approx(robots[-1].theta, abs=1e-12)
    assert controls[-1].pose.position.x == episode.control_targets[-1].x
