import copy
import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path

import pytest
import yaml

from study.config import SECTIONS, ConfigError, StudyConfig, load, resolve
from study.errors import StudyError

ROOT = Path(__file__).resolve().parents[2]

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"
RAW = yaml.safe_load(PARAMS.read_text())


def raw_params(overrides: Mapping | None = None) -> dict:
    """The repository's params.yaml, parsed, with ``overrides`` merged in key by key (at any depth)."""

    def merge(base: dict, changes: Mapping) -> dict:
        for key, value in changes.items():
            if isinstance(value, Mapping) and isinstance(base.get(key), dict):
                merge(base[key], value)
            else:
                base[key] = copy.deepcopy(value)
        return base

    return merge(copy.deepcopy(RAW), overrides or {})


def test_the_action_radius_is_per_approach_and_the_thesis_profile_keeps_its_own_scales():
    assert resolve(raw_params()).env.action_radius_m == {"control": 2.0, "direct": None}  # section 20's A/B
    raw = raw_params({"env": {"action_radius_m": {"direct": 0.4}}})
    assert resolve(raw).env.action_radius_m == {"control": 2.0, "direct": 0.4}
    assert resolve(raw, "thesis").env.action_radius_m == {"control": None, "direct": None}  # field coordinates
    assert resolve(raw_params({"env": {"action_radius_m": {}}})).env.action_radius_m == {"control": 2.0,
                                                                                          "direct": None}


def test_repository_params_resolve_for_every_profile():
    default = load(PARAMS)
    assert default.profile == "default"
    thesis = load(PARAMS, "thesis")
    assert thesis.train.total_timesteps == 2_000_000
    # The thesis's set-up: DDPG, a 40 Hz agent, the intermediate target in field coordinates.
    assert thesis.train.algorithm == "ddpg" and thesis.env.action_repeat == 1
    assert thesis.env.control_action_origin == "field" and thesis.train.gamma == 0.99
    smoke = load(PARAMS, "smoke")
    assert smoke.train.total_timesteps < 1000
    assert smoke.env.field == default.env.field  # untouched sections keep the defaults


def test_the_thesis_profile_trains_on_the_thesis_observation_and_the_default_adds_relative_values():
    from study.stage import Stage, make_env

    stage = Stage("final", "direct", "zero", 0)
    assert make_env(load(PARAMS, "thesis"), stage).observation_space.shape == (17,)
    assert make_env(load(PARAMS), stage).observation_space.shape == (24,)


@pytest.mark.parametrize(("key", "value", "message"), [
    ("algorithm", "ppo", r"unknown algorithm 'ppo' in train\.algorithm \(valid algorithms: ddpg, td3, sac\)"),
    ("patience", 0, r"train\.patience"),
])
def test_bad_algorithm_and_patience_are_named(key, value, message):
    with pytest.raises(ConfigError, match=message):
        resolve(raw_params({"train": {key: value}}))


def test_config_errors_are_study_errors_and_still_value_errors():
    assert issubclass(ConfigError, StudyError)
    assert issubclass(ConfigError, ValueError)


def test_the_config_classes_have_no_defaults_and_params_yaml_lists_every_key():
    for name, cls in SECTIONS.items():
        assert set(RAW[name]) == {f.name for f in dataclasses.fields(cls)}, name
        if name == "control":  # sim.control.ControlParams is sim's and keeps its defaults
            continue
        for spec in dataclasses.fields(cls):
            assert spec.default is dataclasses.MISSING and spec.default_factory is dataclasses.MISSING, (
                f"{cls.__name__}.{spec.name} has a default: its one home is params.yaml")
    for spec in dataclasses.fields(StudyConfig):
        assert spec.default is dataclasses.MISSING and spec.default_factory is dataclasses.MISSING


@pytest.mark.parametrize(("section", "key"), [("train", "gamma"), ("evaluate", "seed"), ("env", "field"),
                                              ("evaluate", "velocity_estimate_window_s"),
                                              ("control", "max_angular_velocity_rad_s")])
def test_a_missing_key_is_named_with_the_fix(section, key):
    raw = raw_params()
    del raw[section][key]
    with pytest.raises(ConfigError, match=rf"{section}\.{key} is missing; add it to params\.yaml"):
        resolve(raw)


def test_a_missing_section_is_named_with_its_keys():
    raw = raw_params()
    del raw["evaluate"]
    with pytest.raises(ConfigError, match="no section 'evaluate'; add it to params.yaml with its keys max_episode"):
        resolve(raw)


@pytest.mark.parametrize("selected", [None, "default", "smoke"])
def test_every_profile_is_validated_even_when_another_is_selected(selected):
    raw = raw_params({"profiles": {"thesis": {"train": {"gamma": 1.5}}}})
    with pytest.raises(ConfigError, match=r"^profiles\.thesis: train\.gamma must lie in \(0, 1\], got 1\.5"):
        resolve(raw, selected)
    raw = raw_params({"profiles": {"smoke": {"evaluate": {"seeed": 3}}}})
    with pytest.raises(ConfigError, match=r"^profiles\.smoke: unknown key evaluate\.seeed; did you mean 'seed'"):
        resolve(raw, "thesis")


def test_a_profile_may_not_be_called_default():
    with pytest.raises(ConfigError, match="profiles.default"):
        resolve(raw_params({"profiles": {"default": {}}}))


def test_reward_params_derive_bounds_and_take_the_variants_own_weights():
    raw = raw_params({
        "env": {"field": "div_a", "min_separation_m": 0.5},
        "control": {"angle_adjust_radius_m": 0.08},
        "reward": {"weights": {"final": {"k_angle": 0.5}}},
    })
    raw["reward"]["weights"]["angle_full_path"] = {}
    config = resolve(raw)
    params = config.reward_params("final")
    assert params.max_position_m == pytest.approx(7.8)  # max(4.5, 6 + 1.8)
    assert params.angle_adjust_radius_m == 0.08
    assert params.k_angle == 0.5
    assert params.k_distance == 20.0  # the repository's weight, merged
    assert config.reward_params("angle_full_path").k_angle == 1.0  # RewardParams's weight of 1
    with pytest.raises(ConfigError, match="unknown key reward.max_position_m"):
        resolve(raw_params({"reward": {"max_position_m": 5.0}}))


def test_a_variant_without_weights_is_an_error_not_a_hidden_default():
    raw = raw_params()
    del raw["reward"]["weights"]["initial"]
    with pytest.raises(ConfigError, match="reward.weights has no entry for initial"):
        resolve(raw)
    raw["matrix"]["variants"].remove("initial")
    config = resolve(raw)
    with pytest.raises(ConfigError, match="no entry for variant 'initial'; add `initial: {}`"):
        config.reward_params("initial")


def test_evaluation_tolerances_are_independent_of_the_training_rewards():
    config = resolve(raw_params({"reward": {"distance_tolerance_m": 0.3, "angle_tolerance_rad": 0.5,
                                            "velocity_tolerance_m_s": 0.6}}))
    assert config.evaluation_tolerances() == (0.10, 0.1309, 0.20)  # the thesis's, reference section 6
    assert config.evaluation_tolerances() == load(PARAMS).evaluation_tolerances()
    training = config.reward_params("final")
    evaluation = config.evaluation_reward_params("final")
    assert (training.distance_tolerance_m, training.angle_tolerance_rad, training.velocity_tolerance_m_s) == (
        0.3, 0.5, 0.6)
    assert (evaluation.distance_tolerance_m, evaluation.angle_tolerance_rad, evaluation.velocity_tolerance_m_s) == (
        0.10, 0.1309, 0.20)
    assert dataclasses.replace(evaluation, distance_tolerance_m=0.3, angle_tolerance_rad=0.5,
                               velocity_tolerance_m_s=0.6) == training  # nothing else differs
    tighter = resolve(raw_params({"evaluate": {"distance_tolerance_m": 0.05}}))
    assert tighter.evaluation_tolerances().distance_m == 0.05
    assert tighter.reward_params("final").distance_tolerance_m == 0.10


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"trian": {}}, "unknown section 'trian'; did you mean 'train'"),
        ({"train": {"total_timestep": 5}}, r"unknown key train.total_timestep; did you mean 'total_timesteps'"),
        ({"reward": {"weights": {"final": {"k_angel": 1.0}}}}, "did you mean 'k_angle'"),
        ({"reward": {"weights": {"finale": {}}}}, "did you mean 'final'"),
        ({"reward": {"weights": {"final": {"k_angle": -1.0}}}}, r"reward.weights.final.k_angle must be >= 0"),
        ({"matrix": {"variants": ["inital"]}}, "did you mean 'initial'"),
        ({"matrix": {"seeds": [0, 0]}}, "distinct"),
        ({"matrix": {"seeds": [-1]}}, r"matrix.seeds\[0\] must be >= 0"),
        ({"matrix": {"approaches": []}}, "matrix.approaches must not be empty"),
        ({"matrix": {"approaches": ["hierarchical"]}}, "unknown approach 'hierarchical'"),
        ({"matrix": {"moving_stages": {"finale-control-0": {"variant": "finale", "approach": "control", "seed": 0}}}},
         "unknown variant 'finale'.*did you mean 'final'"),
        ({"matrix": {"moving_stages": {"final-control-7": {"variant": "final", "approach": "direct", "seed": 0}}}},
         "must be named final-direct-0"),
        ({"matrix": {"moving_stages": {"final-control-5": {"variant": "final", "approach": "control"}}}},
         "exactly variant, approach, seed"),
        ({"matrix": {"moving_stages": {"final-control--1": {"variant": "final", "approach": "control", "seed": -1}}}},
         r"seed must be an integer >= 0"),
        ({"matrix": {"residual_stages": {"final-zero-3": {"variant": "final", "target_velocity": "zero", "seed": 0}}}},
         "must be named final-zero-0"),
        ({"matrix": {"residual_stages": {"final-still-0": {"variant": "final", "target_velocity": "still", "seed": 0}}}},
         "unknown target velocity 'still' in matrix.residual_stages.final-still-0.target_velocity"),
        ({"matrix": {"residual_stages": {"time_to_goal-zero-0": {"variant": "time_to_goal", "target_velocity": "zero",
                                                                  "seed": 0}}}},
         "unknown variant 'time_to_goal' in matrix.residual_stages.time_to_goal-zero-0.variant.*did you mean 'time_to_go'"),
        ({"matrix": {"residual_stages": {"zero-9": {"seed": 9}}}}, "exactly variant, target_velocity, seed"),
        ({"reward": {"weights": {"time_to_go": {"k_tme": 1.0}}}}, "did you mean 'k_time'"),
        ({"residual": {"scale": 0.0}}, r"residual.scale must lie in \(0, 1\]"),
        ({"residual": {"action_repeat": 0}}, "residual.action_repeat must be"),
        ({"residual": {"start_at_follower": "yes please"}}, "residual.start_at_follower"),
        ({"residual": {"train": {"gama": 0.95}}}, r"unknown key residual.train.gama; did you mean 'gamma'"),
        ({"residual": {"train": {"algorithm": "sac"}}},
         "with residual.train's and residual.train_at_rest's overrides: train.gradient_update numpy"),
        ({"moving": {"train": {"gama": 0.95}}}, r"unknown key moving.train.gama; did you mean 'gamma'"),
        ({"moving": {"train": {"gamma": 1.5}}}, r"moving.train.gamma must lie in \(0, 1\]"),
        ({"moving": {"train": {"buffer_size": 100}}}, "with moving.train's overrides: train.batch_size \\d+ exceeds"),
        ({"moving": {"hindsight_goals": -1}}, "moving.hindsight_goals must be >= 0"),
        ({"train": {"batch_size": "big"}}, "train.batch_size must be an integer"),
        ({"train": {"evaluate_at_start": "yes"}}, "train.evaluate_at_start must be true or false"),
        ({"train": {"critic_burn_in": -5}}, "train.critic_burn_in must be >= 0"),
        ({"train": {"bc_alpha": 0.0}}, "train.bc_alpha must be > 0"),
        ({"train": {"policy_delay": 0}}, "train.policy_delay must be > 0"),
        ({"train": {"policy_delay": 2, "algorithm": "sac", "gradient_update": "sb3"}},
         "train.policy_delay 2 is DDPG's and TD3's"),
        ({"train": {"bc_alpha": 2.5, "gradient_update": "sb3"}}, "train.bc_alpha 2.5 needs train.gradient_update numpy"),
        ({"residual": {"train": {"critic_burn_in": 1000, "gradient_update": "sb3", "bc_alpha": None},
                       "train_at_rest": {"bc_alpha": None}}},
         "with residual.train's and residual.train_at_rest's overrides: train.critic_burn_in 1000 needs "
         "train.gradient_update numpy"),
        ({"residual": {"train_at_rest": {"bc_alfa": 5.0}}},
         r"unknown key residual.train_at_rest.bc_alfa; did you mean 'bc_alpha'"),
        ({"residual": {"train": {"gradient_update": "sb3", "bc_alpha": None}}},
         "with residual.train's and residual.train_at_rest's overrides: train.bc_alpha 10.0 needs"),
        ({"train": {"learning_rate": "fast"}}, "train.learning_rate must be a number"),
        ({"env": {"ball_collides": "no"}}, "env.ball_collides must be true or false"),
        ({"train": {"net_arch": 64}}, "train.net_arch must be a list"),
        ({"train": {"net_arch": []}}, "train.net_arch must not be empty"),
        ({"train": {"net_arch": [64, 0]}}, r"train.net_arch\[1\] must be > 0, got 0"),
        ({"train": {"total_timesteps": 0}}, "train.total_timesteps must be > 0"),
        ({"train": {"learning_rate": 1.0}}, r"train.learning_rate must lie in \(0, 1\)"),
        ({"train": {"gamma": 0.0}}, r"train.gamma must lie in \(0, 1\]"),
        ({"train": {"tau": 1.01}}, r"train.tau must lie in \(0, 1\]"),
        ({"train": {"learning_starts": -1}}, "train.learning_starts must be >= 0"),
        ({"train": {"action_noise_sigma": -0.1}}, "train.action_noise_sigma must be finite and >= 0, got -0.1"),
        ({"train": {"action_noise_sigma": {"control": 0.05, "direct": -0.2, "residual": 0.05}}},
         "train.action_noise_sigma.direct must be finite and >= 0, got -0.2"),
        ({"train": {"action_noise_sigma": {"control": 0.05, "drect": 0.2, "residual": 0.05}}},
         "unknown key train.action_noise_sigma.drect; did you mean 'direct'"),
        ({"moving": {"train": {"action_noise_sigma": {"control": 0.05, "direct": 0.2}}}},
         "moving.train.action_noise_sigma has no sigma for residual: name every approach"),
        ({"train": {"action_noise_sigma": "loud"}},
         "train.action_noise_sigma must be a number or a mapping of approaches to numbers, got str 'loud'"),
        ({"train": {"action_noise_sigma": {"control": True, "direct": 0.2, "residual": 0.05}}},
         "train.action_noise_sigma.control must be a number, got bool True"),
        ({"moving": {"train": {"action_noise_sigma": float("nan")}}},
         "moving.train.action_noise_sigma must be finite and >= 0, got nan"),
        ({"train": {"batch_size": 512, "buffer_size": 256}}, "train.batch_size 512 exceeds train.buffer_size 256"),
        ({"train": {"eval_targets": 0}}, "train.eval_targets must be >= 1"),
        ({"train": {"short_hop_fraction": 1.5}}, "train.short_hop_fraction must be <= 1"),
        ({"train": {"short_hop_fraction": 0.3, "short_hop_max_m": 0.4}},
         "train.short_hop_max_m 0.4 m must lie above env.min_separation_m"),
        ({"train": {"short_hop_fraction": 0.3, "short_hop_max_m": 3.6}},
         r"train.short_hop_max_m 3.6 m .* below 3.6 m \(the longest hop on field 'hardware'\)"),
        ({"train": {"stop_at_success": 1.5}}, "train.stop_at_success must lie in"),
        ({"train": {"eval_every": 0}}, "train.eval_every must be > 0"),
        ({"train": {"gradient_steps": -1}}, "train.gradient_steps must be > 0"),
        ({"reward": {"distance_tolerance_m": -0.1}}, "reward.distance_tolerance_m must be > 0"),
        ({"reward": {"angle_tolerance_rad": 3.2}}, "reward.angle_tolerance_rad must be < pi"),
        ({"reward": {"success_bonus": -1.0}}, "reward.success_bonus must be >= 0"),
        ({"env": {"field": "moon"}}, "valid fields: div_a, div_b, hardware"),
        ({"env": {"min_separation_m": 4.0}}, "does not fit on field 'hardware'"),
        ({"env": {"max_velocity_m_s": 0.0}}, "env.max_velocity_m_s must be > 0"),
        ({"env": {"action_repeat": 0}}, "env.action_repeat must be >= 1"),
        ({"env": {"action_radius_m": {"control": 0.0}}}, "env.action_radius_m.control must be > 0"),
        ({"env": {"action_radius_m": {"direct": math.nan}}}, "env.action_radius_m.direct must be finite, got nan"),
        ({"env": {"action_radius_m": {"residual": 1.0}}}, "unknown key env.action_radius_m.residual; valid keys: control, direct$"),
        ({"env": {"action_radius_m": 0.3}}, "env.action_radius_m must be a mapping"),
        ({"env": {"control_action_origin": "field"}},
         "env.action_radius_m.control 2.0 .* needs env.control_action_origin: target, not 'field'"),
        ({"env": {"action_repeat": 5, "max_episode_steps": 4}}, "env.action_repeat 5 exceeds env.max_episode_steps"),
        ({"control": {"angle_kp": 0.0}}, "control: ControlParams.angle_kp must be positive"),
        ({"control": {"angle_kp": "fast"}}, "control.angle_kp must be a number"),
        ({"control": {"angel_kp": 1.0}}, "unknown key control.angel_kp; did you mean 'angle_kp'"),
        ({"profile": "quick"}, "unknown profile 'quick'; valid profiles: default, thesis, smoke"),
        ({"profiles": {"fast": {"trian": {}}}, "profile": "fast"}, "unknown section profiles.fast.trian"),
        ({"evaluate": {"max_episode_steps": 0}}, "evaluate.max_episode_steps must be > 0"),
        ({"evaluate": {"seed": -1}}, "evaluate.seed must be >= 0, got -1"),
        ({"evaluate": {"diagonal_runs": 0}}, "evaluate.diagonal_runs must be > 0"),
        ({"evaluate": {"random_targets": -1}}, "evaluate.random_targets must be >= 0"),
        ({"evaluate": {"position_noise_m": -0.001}}, "evaluate.position_noise_m must be >= 0"),
        ({"evaluate": {"angle_noise_rad": 4.0}}, "evaluate.angle_noise_rad must be < pi"),
        ({"evaluate": {"start_jitter_m": -0.01}}, "evaluate.start_jitter_m must be >= 0"),
        ({"evaluate": {"distance_tolerance_m": 0.0}}, "evaluate.distance_tolerance_m must be > 0"),
        ({"evaluate": {"angle_tolerance_rad": math.pi}}, "evaluate.angle_tolerance_rad must be < pi"),
        ({"evaluate": {"velocity_tolerance_m_s": -0.2}}, "evaluate.velocity_tolerance_m_s must be > 0"),
        ({"evaluate": {"velocity_estimate_window_s": 0.0}}, "evaluate.velocity_estimate_window_s must be > 0"),
        ({"evaluate": {"velocity_estimate_window_s": 10.0, "max_episode_steps": 400}},
         r"velocity_estimate_window_s 10.0 s must be shorter than an evaluation run \(10 s"),
    ],
)
def test_bad_params_give_one_clear_message(overrides, message):
    with pytest.raises(ConfigError, match=message):
        resolve(raw_params(overrides))


def test_an_optional_value_may_be_null():
    assert resolve(raw_params({"train": {"stop_at_success": None}})).train.stop_at_success is None


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load(tmp_path / "params.yaml")
    broken = tmp_path / "broken.yaml"
    broken.write_text("train: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load(broken)


def test_moving_train_overrides_train_for_stages_with_random_target_velocities_only():
    config = resolve(raw_params({"moving": {"train": {"gamma": 0.97, "buffer_size": 400000}}}))
    moving, zero = config.for_stage("random"), config.for_stage("zero")
    assert (moving.train.gamma, moving.train.buffer_size) == (0.97, 400000)
    assert zero is config and config.train.gamma == 0.90
    undone = {key: getattr(config.train, key) for key in config.moving.train}  # the arm's and params.yaml's own
    assert dataclasses.replace(moving.train, **undone) == config.train  # nothing else moves
    assert load(PARAMS).for_stage("random").train == dataclasses.replace(load(PARAMS).train,
                                                                      **load(PARAMS).moving.train)


def test_residual_train_at_rest_overrides_residual_train_for_the_residual_stages_at_rest_only():
    config = resolve(raw_params({"residual": {"train": {"bc_alpha": 2.5, "gamma": 0.95},
                                              "train_at_rest": {"bc_alpha": 10.0}}}))
    at_rest, moving = config.for_stage("zero", "residual"), config.for_stage("random", "residual")
    assert (at_rest.train.bc_alpha, at_rest.train.gamma) == (10.0, 0.95)
    assert (moving.train.bc_alpha, moving.train.gamma) == (2.5, 0.95)
    assert config.for_stage("zero", "direct").train.bc_alpha is None  # the thesis's approaches read neither
    assert at_rest.for_stage("zero", "residual") == at_rest


def test_a_per_approach_action_noise_sigma_resolves_to_each_stages_own():
    config = load(PARAMS)
    sigmas = {(velocity, approach): config.for_stage(velocity, approach).train.action_noise_sigma
              for velocity in ("zero", "random") for approach in ("control", "direct", "residual")}
    assert sigmas == {("zero", "control"): 0.05, ("zero", "direct"): 0.2, ("zero", "residual"): 0.05,
                      ("random", "control"): 0.05, ("random", "direct"): 0.05, ("random", "residual"): 0.05}
    direct = config.for_stage("zero", "direct")
    assert direct.for_stage("zero", "direct") == direct  # resolved once, the same after
    assert config.for_stage("zero").train.action_noise_sigma == {"control": 0.05, "direct": 0.2, "residual": 0.05}
    assert dataclasses.replace(direct.train, action_noise_sigma=config.train.action_noise_sigma) == config.train
    thesis = load(PARAMS, "thesis")  # one number for every approach: the thesis's 0.1
    assert {thesis.for_stage(velocity, approach).train.action_noise_sigma
            for velocity, approach in sigmas} == {0.1}
    assert [config.train.noise_sigma(approach) for approach in ("control", "direct", "residual")] == [0.05, 0.2, 0.05]
    assert thesis.train.noise_sigma("direct") == 0.1
    with pytest.raises(StudyError, match="approach 'drect'"):
        config.train.noise_sigma("drect")


def test_residual_turn_reaches_the_residual_stages_environment_and_a_bad_one_is_named():
    from study.stage import Stage, make_env

    config = resolve(raw_params({"residual": {"turn": "heading", "heading_range_rad": 1.0}}))
    env = make_env(config.for_stage("zero", "residual"), Stage("time_to_go", "residual", "zero", 0))
    assert (env.action_type.turn, env.action_type.heading_range_rad) == ("heading", 1.0)
    assert config.stage_params("evaluate_residual", "time_to_go")["residual"] == {
        "scale": config.residual.scale, "action_repeat": config.residual.action_repeat, "turn": "heading",
        "heading_range_rad": 1.0}
    assert load(PARAMS).residual.turn == "omega"  # the default: the omega correction
    with pytest.raises(ConfigError, match=r"unknown residual turn 'yaw' in residual\.turn "
                                          r"\(valid residual turns: omega, heading\)"):
        resolve(raw_params({"residual": {"turn": "yaw"}}))
    with pytest.raises(ConfigError, match=r"residual\.heading_range_rad must be <= pi, got 4"):
        resolve(raw_params({"residual": {"heading_range_rad": 4}}))


def test_the_thesis_profile_trains_its_moving_stages_as_the_others_without_relabelling():
    thesis = load(PARAMS, "thesis")
    assert thesis.moving.hindsight_goals == 0
    assert thesis.for_stage("random").train == thesis.train


def test_potential_shaping_discounts_the_moving_stages_progress_at_their_gamma_per_tick():
    config = resolve(raw_params({"moving": {"potential_shaping": True, "train": {"gamma": 0.95}}}))
    per_tick = 0.95 ** (1.0 / config.env.action_repeat)
    assert config.reward_params("final", "random").progress_discount == pytest.approx(per_tick)
    assert config.reward_params("final", "zero").progress_discount == 1.0
    assert config.reward_params("final").progress_discount == 1.0  # the zero stages' and the evaluation's
    assert config.evaluation_reward_params("final").progress_discount == 1.0
    plain = resolve(raw_params({"moving": {"potential_shaping": False}}))
    assert plain.reward_params("final", "random").progress_discount == 1.0
    assert load(PARAMS, "thesis").reward_params("final", "random").progress_discount == 1.0


def test_residual_potential_shaping_discounts_the_residual_stages_progress_with_either_target_velocity():
    config = resolve(raw_params({"residual": {"potential_shaping": True, "action_repeat": 4,
                                              "train": {"gamma": 0.95}}}))
    per_tick = 0.95 ** (1.0 / 4)
    assert config.reward_params("final", "zero", "residual").progress_discount == pytest.approx(per_tick)
    assert config.reward_params("final", "random", "residual").progress_discount == pytest.approx(per_tick)
    assert config.reward_params("final", "zero", "direct").progress_discount == 1.0  # the thesis's approaches
    assert config.reward_params("final", "random", "direct").progress_discount == 1.0
    plain = resolve(raw_params({"residual": {"potential_shaping": False}, "moving": {"potential_shaping": True}}))
    assert plain.reward_params("final", "random", "residual").progress_discount == 1.0  # residual's own switch
    assert plain.reward_params("final", "random", "direct").progress_discount < 1.0


def test_the_plan_at_rest_is_per_approach_observed_by_control_by_default_and_never_in_the_thesis_profile():
    from study.stage import Stage, make_env

    config = load(PARAMS)
    assert config.env.plan_observation == {"control": True, "direct": False}  # section 26's A/B
    assert load(PARAMS, "thesis").env.plan_observation == {"control": False, "direct": False}
    assert [config.observes_plan("zero", approach) for approach in ("control", "direct", "residual")] == [True, False,
                                                                                                          True]
    assert not config.observes_plan("zero")  # no approach: the thesis's observation
    assert not load(PARAMS, "thesis").observes_plan("zero", "control")
    replaced = raw_params({"profiles": {"plan-direct": {"env": {"plan_observation": {"direct": True}}}}})
    assert resolve(replaced, "plan-direct").env.plan_observation == {"control": False, "direct": True}  # one left out
    width = {approach: make_env(config, Stage("final", approach, "zero", 0)).observation_space.shape[0]
             for approach in ("control", "direct")}
    assert width["control"] == width["direct"] + 3  # the follower's <v_x, v_y, omega>
    assert config.stage_params("evaluate", "final")["env"]["plan_observation"] == {"control": True, "direct": False}


@pytest.mark.parametrize(
    ("plan_observation", "message"),
    [
        ({"residual": True}, "unknown key env.plan_observation.residual; valid keys: control, direct$"),
        ({"contrl": True}, "unknown key env.plan_observation.contrl; did you mean 'control'"),
        ({"control": "yes"}, "env.plan_observation.control must be true or false, got 'yes'"),
        (True, "env.plan_observation must be a mapping"),
    ],
)
def test_a_bad_plan_observation_at_rest_is_named(plan_observation, message):
    with pytest.raises(StudyError, match=message):
        resolve(raw_params({"env": {"plan_observation": plan_observation}}))


def test_plan_observation_is_observed_by_the_moving_stages_and_their_evaluations_only():
    from study.scoring.evaluate import evaluation_env
    from study.stage import Stage, make_env

    config = resolve(raw_params({"moving": {"plan_observation": True}}))
    assert config.observes_plan("random") and not config.observes_plan("zero")
    assert not load(PARAMS, "thesis").observes_plan("random")
    moving, standing = Stage("final", "direct", "random", 0), Stage("final", "direct", "zero", 0)
    width = make_env(config, standing).observation_space.shape[0]
    assert make_env(config, moving).observation_space.shape[0] == width + 3
    # a model trained on moving targets observes the same layout on the standing diagonal
    assert evaluation_env(config, moving, "final", "zero", None).observation_space.shape[0] == width + 3
    assert evaluation_env(config, standing, "final", "zero", None).observation_space.shape[0] == width
    assert evaluation_env(config, moving, None, "random", 1).observation_space.shape[0] == width  # a baseline's
    assert config.stage_params("evaluate_moving", "final")["moving"] == {"plan_observation": True}
    assert "moving" not in config.stage_params("evaluate", "final")


def _write(tmp_path, text):
    path = tmp_path / "params.yaml"
    path.write_text(text)
    return path


def test_a_key_written_twice_is_refused_with_both_lines(tmp_path):
    import re
    text = re.sub(r"(?m)^(train:.*)$", r"\1\n  gamma: 0.5", (ROOT / "params.yaml").read_text(), count=1)
    line = text.splitlines().index("  gamma: 0.5") + 1
    second = next(n for n, row in enumerate(text.splitlines(), 1) if n > line and row.startswith("  gamma:"))
    with pytest.raises(ConfigError, match=rf"params.yaml: key 'gamma' is written twice in one mapping "
                                          rf"\(lines {line} and {second}\); keep one of them"):
        load(_write(tmp_path, text))


def test_a_number_in_exponent_form_without_a_dot_is_the_number_it_means(tmp_path):
    text = (ROOT / "params.yaml").read_text()
    raw = yaml.safe_load(text)
    rate = raw["train"]["learning_rate"]
    spelled = f"{rate:.0e}".replace("e-0", "e-")  # 1e-3, which PyYAML alone reads as a string
    assert float(spelled) == rate and "." not in spelled
    import re
    changed = re.sub(r"(?m)^(  learning_rate: ).*$", rf"\g<1>{spelled}", text, count=1)
    assert changed != text
    assert load(_write(tmp_path, changed)).train.learning_rate == rate


def test_a_params_path_that_is_a_directory_or_a_list_is_named(tmp_path):
    with pytest.raises(ConfigError, match="is a directory; pass the params file itself"):
        load(tmp_path)
    with pytest.raises(ConfigError, match=r"params.yaml must be a mapping of sections .*got a YAML list"):
        load(_write(tmp_path, "- train\n- evaluate\n"))


@pytest.mark.parametrize(("overrides", "message"), [
    ({"train": {"gamma": float("nan")}}, r"^train\.gamma must be finite, got nan$"),
    ({"train": {"batch_size": True}}, r"^train\.batch_size must be an integer, got bool True$"),
    ({"train": {"batch_size": 256.0}}, r"^train\.batch_size must be an integer, got float 256\.0$"),
    ({"env": {"max_velocity_m_s": "2"}}, r"^env\.max_velocity_m_s must be a number, got str '2'$"),
    ({"reward": {"weights": {"final": {"k_angle": float("inf")}}}}, r"^reward\.weights\.final\.k_angle must be finite"),
    ({"moving": {"train": {"net_arch": [64, -1]}}}, r"^moving\.train\.net_arch\[1\] must be > 0, got -1$"),
    ({"moving": {"train": {"stop_at_success": 0.0}}}, r"^moving\.train\.stop_at_success must lie in \(0, 1\]"),
    ({"reward": {"angle_tolerance_rad": 0.0}}, r"^reward\.angle_tolerance_rad must be > 0, got 0\.0$"),
    ({"train": {1: 5}}, r"^section 'train' has key 1: keys are names"),
])
def test_pydantic_checks_types_strictly_and_the_message_keeps_the_keys_path(overrides, message):
    with pytest.raises(ConfigError, match=message):
        resolve(raw_params(overrides))


def test_missing_keys_of_one_section_are_named_together():
    raw = raw_params()
    del raw["train"]["gamma"], raw["train"]["tau"]
    with pytest.raises(ConfigError, match=r"^train\.tau, train\.gamma are missing; add them to params\.yaml"):
        resolve(raw)


def test_the_sections_are_pydantic_dataclasses_that_check_a_replaced_value_too():
    import pydantic

    config = load(PARAMS)
    for name, cls in SECTIONS.items():
        if name != "control":  # sim's own dataclass; study.config.ControlSection checks its keys
            assert pydantic.dataclasses.is_pydantic_dataclass(cls), name
    assert dataclasses.replace(config.train, gamma=0.5).gamma == 0.5
    with pytest.raises(pydantic.ValidationError):
        dataclasses.replace(config.train, gamma=1.5)
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.train.gamma = 0.5
