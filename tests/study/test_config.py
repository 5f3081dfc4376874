from pathlib import Path

import pytest

from study.config import ConfigError, load, resolve

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"


def test_repository_params_resolve_for_every_profile():
    default = load(PARAMS)
    assert default.profile == "default"
    thesis = load(PARAMS, "thesis")
    assert thesis.train.total_timesteps == 2_000_000
    smoke = load(PARAMS, "smoke")
    assert smoke.train.total_timesteps < 1000
    assert smoke.env.field == default.env.field  # untouched sections keep the defaults


def test_the_thesis_profile_trains_on_the_thesis_observation_and_the_default_adds_relative_values():
    from study.train import Stage, make_env

    stage = Stage("final", "direct", "zero", 0)
    assert make_env(load(PARAMS, "thesis"), stage).observation_space.shape == (17,)
    assert make_env(load(PARAMS), stage).observation_space.shape == (24,)


def test_reward_params_derive_bounds_and_take_the_variants_own_weights():
    config = resolve(
        {
            "env": {"field": "div_a"},
            "control": {"angle_adjust_radius_m": 0.08},
            "reward": {"weights": {"final": {"k_angle": 0.5}}},
        }
    )
    params = config.reward_params("final")
    assert params.max_position_m == pytest.approx(7.8)  # max(4.5, 6 + 1.8)
    assert params.angle_adjust_radius_m == 0.08
    assert params.k_angle == 0.5
    assert config.reward_params("angle_full_path").k_angle == 1.0
    with pytest.raises(ConfigError, match="unknown key reward.max_position_m"):
        resolve({"reward": {"max_position_m": 5.0}})


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        ({"trian": {}}, "unknown section 'trian'; did you mean 'train'"),
        ({"train": {"total_timestep": 5}}, r"unknown key train.total_timestep; did you mean 'total_timesteps'"),
        ({"reward": {"weights": {"final": {"k_angel": 1.0}}}}, "did you mean 'k_angle'"),
        ({"reward": {"weights": {"finale": {}}}}, "did you mean 'final'"),
        ({"matrix": {"variants": ["inital"]}}, "did you mean 'initial'"),
        ({"matrix": {"seeds": [0, 0]}}, "distinct"),
        ({"train": {"batch_size": "big"}}, "train.batch_size must be an integer"),
        ({"train": {"learning_rate": "fast"}}, "train.learning_rate must be a number"),
        ({"env": {"ball_collides": "no"}}, "env.ball_collides must be true or false"),
        ({"train": {"net_arch": 64}}, "train.net_arch must be a list"),
        ({"train": {"total_timesteps": 0}}, "train.total_timesteps must be > 0"),
        ({"reward": {"distance_tolerance_m": -0.1}}, "must be > 0"),
        ({"env": {"field": "moon"}}, "valid fields: div_a, div_b, hardware"),
        ({"control": {"angle_kp": 0.0}}, "angle_kp must be positive"),
        ({"control": {"angle_kp": "fast"}}, "control.angle_kp must be a number"),
        ({"profile": "quick"}, "unknown profile 'quick'; valid profiles: default"),
        ({"profiles": {"fast": {"trian": {}}}, "profile": "fast"}, "unknown section profiles.fast.trian"),
        ({"env": {"min_separation_m": 4.0}}, "does not fit on field 'hardware'"),
        ({"env": {"max_velocity_m_s": 0.0}}, "env.max_velocity_m_s must be > 0"),
        ({"env": {"action_repeat": 0}}, "env.action_repeat must be >= 1"),
        ({"train": {"stop_at_success": 1.5}}, "train.stop_at_success must lie in"),
        ({"train": {"eval_every": 0}}, "train.eval_every must be > 0"),
        ({"reward": {"success_bonus": -1.0}}, "reward.success_bonus must be >= 0"),
        ({"evaluate": {"max_episode_steps": 0}}, "evaluate.max_episode_steps must be > 0"),
    ],
)
def test_bad_params_give_one_clear_message(raw, message):
    with pytest.raises(ConfigError, match=message):
        resolve(raw)


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load(tmp_path / "params.yaml")
    broken = tmp_path / "broken.yaml"
    broken.write_text("train: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load(broken)
