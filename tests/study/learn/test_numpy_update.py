import copy
import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import DDPG, SAC, TD3
from torch import nn

from study.config import ConfigError, load, resolve
from study.learn import numpy_update
from study.learn.numpy_update import UnsupportedNetworkError, with_numpy_update
from study.learn.train import algorithm_class, build_model, quiet_logger
from study.policy.algorithms import ALGORITHMS
from tests.study.test_config import PARAMS, raw_params

BATCH = 64


def _model(cls, net=(32, 32), seed=0, **kwargs):
    model = cls("MlpPolicy", gym.make("Pendulum-v1"), learning_starts=0, batch_size=BATCH, buffer_size=2000,
                policy_kwargs={"net_arch": list(net), **kwargs}, seed=seed, device="cpu")
    model.set_logger(quiet_logger())
    return model


def _fill(model, count=1500):
    rng = np.random.default_rng(1)
    for _ in range(count):
        model.replay_buffer.add(rng.standard_normal((1, 3)).astype(np.float32),
                                rng.standard_normal((1, 3)).astype(np.float32),
                                rng.uniform(-1, 1, (1, 1)).astype(np.float32),
                                np.array([rng.standard_normal()]), np.array([rng.random() < 0.05]), [{}])


def _pair(cls, **kwargs):
    """SB3's model and a numpy-update one with the same weights and the same replay buffer."""
    reference = _model(cls, **kwargs)
    _fill(reference)
    ours = _model(with_numpy_update(cls), **kwargs)
    ours.policy.load_state_dict(reference.policy.state_dict())
    ours.replay_buffer = copy.deepcopy(reference.replay_buffer)
    return reference, ours


def _train(model, steps, seed=5):
    np.random.seed(seed)
    th.manual_seed(seed)
    model.train(gradient_steps=steps, batch_size=BATCH)


def _max_difference(a, b):
    return max((x - y).abs().max().item() for x, y in zip(a.policy.state_dict().values(),
                                                          b.policy.state_dict().values(), strict=True))


@pytest.mark.parametrize("cls", [DDPG, TD3])
def test_updates_are_sb3s_to_float32_rounding(cls):
    reference, ours = _pair(cls)
    before = {k: v.clone() for k, v in ours.policy.state_dict().items()}
    _train(reference, 30)
    _train(ours, 30)
    moved = max((v - before[k]).abs().max().item() for k, v in ours.policy.state_dict().items())
    assert moved > 1e-3  # the updates did move the weights
    assert _max_difference(reference, ours) < 1e-5
    assert ours._n_updates == reference._n_updates == 30
    ref_state = reference.actor.optimizer.state_dict()["state"]
    our_state = ours.actor.optimizer.state_dict()["state"]
    assert set(ref_state) == set(our_state)
    for index, state in ref_state.items():  # Adam's moments and step, in torch's own state, for save and resume
        assert float(our_state[index]["step"]) == float(state["step"]) == (30 if cls is DDPG else 15)
        assert th.allclose(our_state[index]["exp_avg"], state["exp_avg"], atol=1e-7)
        assert th.allclose(our_state[index]["exp_avg_sq"], state["exp_avg_sq"], atol=1e-9)


def test_critic_and_actor_gradients_match_torch_autograd():
    reference, ours = _pair(DDPG, net=(16, 8))
    flat = ours._bind_flat()
    rng = np.random.default_rng(3)
    observations = rng.standard_normal((BATCH, 3)).astype(np.float32)
    actions = rng.uniform(-1, 1, (BATCH, 1)).astype(np.float32)
    target = rng.standard_normal((BATCH, 1)).astype(np.float32)
    critic = flat["critic"].layers(ours.policy.critic.q_networks[0])
    values, inputs = numpy_update._forward(critic, np.concatenate([observations, actions], axis=1), squash=False)
    numpy_update._backward(critic, inputs, 2 * (values - target) / BATCH, param_grads=True)
    torch_critic = reference.policy.critic
    loss = th.nn.functional.mse_loss(torch_critic(th.from_numpy(observations), th.from_numpy(actions))[0],
                                     th.from_numpy(target))
    torch_critic.zero_grad()
    loss.backward()
    expected = th.cat([p.grad.flatten() for p in torch_critic.parameters()]).numpy()
    np.testing.assert_allclose(flat["critic"].grads, expected, rtol=1e-4, atol=1e-7)
    assert np.abs(expected).max() > 1e-3

    actor = flat["actor"].layers(ours.policy.actor.mu)
    policy_actions, actor_inputs = numpy_update._forward(actor, observations, squash=True)
    _, inputs = numpy_update._forward(critic, np.concatenate([observations, policy_actions], axis=1), squash=False)
    grad = numpy_update._backward(critic, inputs, np.full((BATCH, 1), -1 / BATCH, dtype=np.float32),
                                  param_grads=False, input_columns=slice(3, None))
    numpy_update._backward(actor, actor_inputs, grad * (1 - policy_actions ** 2), param_grads=True)
    torch_actor = reference.policy.actor
    obs = th.from_numpy(observations)
    actor_loss = -torch_critic.q1_forward(obs, torch_actor(obs)).mean()
    torch_actor.zero_grad()
    actor_loss.backward()
    expected = th.cat([p.grad.flatten() for p in torch_actor.parameters()]).numpy()
    np.testing.assert_allclose(flat["actor"].grads, expected, rtol=1e-4, atol=1e-7)
    np.testing.assert_allclose(policy_actions, torch_actor(obs).detach().numpy(), atol=1e-6)


def test_sampling_draws_the_transitions_sb3s_sample_draws():
    model = _model(DDPG)
    _fill(model)
    np.random.seed(11)
    ours = numpy_update.sample(model.replay_buffer, BATCH)
    np.random.seed(11)
    theirs = model.replay_buffer.sample(BATCH)
    for mine, sb3 in zip(ours[:5], (theirs.observations, theirs.actions, theirs.next_observations,
                                     theirs.rewards, theirs.dones), strict=True):
        assert mine.dtype == np.float32 and mine.shape == tuple(sb3.shape)
        np.testing.assert_array_equal(mine, sb3.numpy())
    assert ours[5] is None


def test_a_saved_and_loaded_model_trains_on_as_the_uninterrupted_one(tmp_path):
    cls = with_numpy_update(TD3)
    straight = _model(cls)
    _fill(straight)
    _train(straight, 10)
    straight.save(tmp_path / "model.zip")
    straight.save_replay_buffer(tmp_path / "buffer.pkl")
    resumed = cls.load(tmp_path / "model.zip", env=gym.make("Pendulum-v1"), device="cpu")
    resumed.set_logger(quiet_logger())
    resumed.load_replay_buffer(tmp_path / "buffer.pkl")
    _train(straight, 10, seed=9)
    _train(resumed, 10, seed=9)
    for a, b in zip(straight.policy.state_dict().values(), resumed.policy.state_dict().values(), strict=True):
        assert th.equal(a, b)  # Adam's moments and step came back with the zip: the same bytes
    assert resumed.predict(np.zeros(3, dtype=np.float32), deterministic=True)[0] == pytest.approx(
        straight.predict(np.zeros(3, dtype=np.float32), deterministic=True)[0])


def test_predict_and_the_saved_zip_see_every_numpy_update(tmp_path):
    model = _model(with_numpy_update(ALGORITHMS["ddpg"]))
    _fill(model)
    observation = np.ones(3, dtype=np.float32)
    before = model.predict(observation, deterministic=True)[0].copy()
    _train(model, 20)
    after = model.predict(observation, deterministic=True)[0]
    assert not np.allclose(before, after)
    with th.no_grad():
        torch_action = model.policy.actor(th.from_numpy(observation[None]))[0].numpy()
    np.testing.assert_allclose(after, model.policy.unscale_action(torch_action), atol=1e-5)
    model.save(tmp_path / "model.zip")
    loaded = ALGORITHMS["ddpg"].load(tmp_path / "model.zip", device="cpu")
    np.testing.assert_allclose(loaded.predict(observation, deterministic=True)[0], after, atol=1e-6)


def test_what_the_numpy_update_does_not_implement_is_refused():
    with pytest.raises(UnsupportedNetworkError, match="DDPG and TD3, not SAC"):
        with_numpy_update(SAC)
    model = _model(with_numpy_update(DDPG), activation_fn=nn.Tanh)
    _fill(model, 200)
    with pytest.raises(UnsupportedNetworkError, match="Linear layers with ReLU"):
        model.train(gradient_steps=1, batch_size=BATCH)
    with pytest.raises(ConfigError, match="train.gradient_update numpy implements ddpg and td3, not sac: set "
                                          "train.gradient_update: sb3"):
        resolve(raw_params({"train": {"algorithm": "sac", "gradient_update": "numpy"}}))
    with pytest.raises(ConfigError, match=r"unknown gradient update 'jax' in train\.gradient_update"):
        resolve(raw_params({"train": {"gradient_update": "jax"}}))


def test_the_stage_model_takes_the_numpy_update_when_params_say_so():
    from study.stage import Stage, make_env

    numpy_config = load(PARAMS, "smoke")
    assert numpy_config.train.gradient_update == "numpy"  # the default profile's, since its A/B
    config = dataclasses.replace(numpy_config, train=dataclasses.replace(numpy_config.train, gradient_update="sb3"))
    assert algorithm_class(config) is ALGORITHMS[config.train.algorithm]
    cls = algorithm_class(numpy_config)
    assert issubclass(cls, numpy_update.NumpyUpdate) and issubclass(cls, ALGORITHMS[config.train.algorithm])
    assert cls.algorithm_name == config.train.algorithm  # saved models load as the plain class
    model = build_model(numpy_config, make_env(numpy_config, Stage("final", "direct", "zero", 0)), 0)
    assert isinstance(model, numpy_update.NumpyUpdate)


@pytest.mark.parametrize("bc_alpha", [None, 2.5])
def test_the_actor_loss_gradient_is_torchs_for_ddpgs_loss_and_td3_bcs(bc_alpha):
    reference, ours = _pair(DDPG, net=(16, 8))
    flat = ours._bind_flat()
    observations = np.random.default_rng(4).standard_normal((BATCH, 3)).astype(np.float32)
    critic = flat["critic"].layers(ours.policy.critic.q_networks[0])
    actor = flat["actor"].layers(ours.policy.actor.mu)
    policy_actions, _ = numpy_update._forward(actor, observations, squash=True)
    grad = numpy_update.actor_loss_gradient(critic, observations, policy_actions, bc_alpha)
    obs = th.from_numpy(observations)
    actions = th.from_numpy(policy_actions).requires_grad_(True)
    q_values = reference.policy.critic.q1_forward(obs, actions)
    loss = -q_values.mean()
    if bc_alpha is not None:  # TD3+BC (Fujimoto and Gu 2021), the behaviour action 0
        loss = -bc_alpha * q_values.mean() / q_values.abs().mean().detach() + th.nn.functional.mse_loss(
            actions, th.zeros_like(actions))
    loss.backward()
    np.testing.assert_allclose(grad, actions.grad.numpy(), rtol=1e-4, atol=1e-7)
    assert np.abs(grad).max() > 1e-4


def test_during_the_critics_burn_in_the_actor_and_its_target_hold_and_the_critic_learns():
    _, ours = _pair(DDPG)
    ours.learning_starts, ours.critic_burn_in = 0, 100
    actor = {k: v.clone() for k, v in ours.policy.actor.state_dict().items()}
    actor_target = {k: v.clone() for k, v in ours.policy.actor_target.state_dict().items()}
    critic = {k: v.clone() for k, v in ours.policy.critic.state_dict().items()}
    critic_target = {k: v.clone() for k, v in ours.policy.critic_target.state_dict().items()}

    def moved(module, before):
        return max((v - before[k]).abs().max().item() for k, v in module.state_dict().items())

    ours.num_timesteps = 99  # still burning in
    _train(ours, 10)
    assert moved(ours.policy.actor, actor) == 0.0 and moved(ours.policy.actor_target, actor_target) == 0.0
    assert moved(ours.policy.critic, critic) > 1e-3 and moved(ours.policy.critic_target, critic_target) > 0.0
    ours.num_timesteps = 100  # burnt in: the actor learns from here
    _train(ours, 10)
    assert moved(ours.policy.actor, actor) > 1e-4 and moved(ours.policy.actor_target, actor_target) > 0.0


def test_the_policy_switches_mode_only_on_a_change_and_a_switch_still_reaches_every_module(tmp_path):
    from study.stage import Stage, make_env

    config = load(PARAMS, "smoke")
    model = build_model(config, make_env(config, Stage("final", "direct", "zero", 0)), 0)
    policy = model.policy
    calls = []
    original = th.nn.Module.train

    def counting_train(self, mode=True):
        calls.append(mode)
        return original(self, mode)

    th.nn.Module.train = counting_train
    try:
        model.learn(300)  # SB3's collection asks for evaluation mode every train_freq steps: 75 times
        during_learning = list(calls)
        calls.clear()
        policy.set_training_mode(False)
        assert calls == []
        policy.set_training_mode(True)  # a real change is passed on, to every module
        assert calls and all(calls) and all(module.training for module in policy.actor.modules())
        assert len(during_learning) == len(calls) and not any(during_learning)  # one switch's module calls
        policy.set_training_mode(False)
        assert not any(module.training for module in [*policy.actor.modules(), *policy.critic.modules()])
    finally:
        th.nn.Module.train = original
    saved = tmp_path / "model.zip"
    model.save(saved)
    loaded = type(model).load(saved, device="cpu")  # the guard comes back with a load
    assert loaded.policy.set_training_mode.__qualname__.startswith("pass_mode_changes_only")


def test_train_policy_delay_sets_ddpgs_delay_and_the_numpy_update_moves_the_actor_every_so_many_steps():
    from study.stage import Stage, make_env

    config = load(PARAMS, "smoke")
    assert config.train.algorithm == "ddpg" and config.train.policy_delay is None
    env = make_env(config, Stage("final", "direct", "zero", 0))
    assert build_model(config, env, 0).policy_delay == 1  # null: DDPG's own
    delayed = dataclasses.replace(config, train=dataclasses.replace(config.train, policy_delay=2))
    assert build_model(delayed, env, 0).policy_delay == 2

    _, ours = _pair(DDPG)
    ours.policy_delay = 2
    snapshot = {name: {k: v.clone() for k, v in getattr(ours.policy, name).state_dict().items()}
                for name in ("actor", "actor_target", "critic_target")}

    def moved(name):
        before = snapshot[name]
        return max((v - before[k]).abs().max().item() for k, v in getattr(ours.policy, name).state_dict().items())

    _train(ours, 1)  # update 1: the critic only
    assert moved("actor") == 0.0 and moved("actor_target") == 0.0 and moved("critic_target") == 0.0
    _train(ours, 1)  # update 2: the actor and both targets
    assert moved("actor") > 0.0 and moved("actor_target") > 0.0 and moved("critic_target") > 0.0
