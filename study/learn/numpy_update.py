"""DDPG's and TD3's gradient update in numpy: SB3's ``TD3.train`` step for step, on flat float32 buffers that
the torch modules view.

Why: a stage's gradient updates are most of its time (docs/performance.md), and under the pinned CPU code path
(study.dispatch) every ``nn.Linear`` product runs MKL's COMPATIBLE SGEMM, 7.8x the host default's time on a
moving stage's shape, while the rest of an update is torch's per-operation overhead on small tensors. Here
one update is the same mathematics in a few dozen numpy calls: the products go through numpy's OpenBLAS,
pinned to its Haswell kernels (AVX2, the same on every host of the project), and Adam and the soft target
update each run once over one buffer per network instead of once per tensor.

What stays SB3's: the algorithm classes, the replay buffer and its sampling (the same draws from numpy's
global generator), the collection loop, the target-policy noise of TD3 (torch's generator, as SB3 draws it),
saving and loading. What this owns: the forward and backward passes of the MLP actor and critics (ReLU hidden
layers; tanh on the actor's output), the critic's mean squared TD error, the actor's ``-Q1`` loss, Adam
(torch's algorithm: bias-corrected moments, ``eps`` added after the square root) and the Polyak update, in
SB3's order: the critics step first, then (every ``policy_delay`` updates) the actor against the updated
critic, then both targets move.

The torch modules' parameters and the torch optimizers' state (``exp_avg``, ``exp_avg_sq``, ``step``) are
views of this module's buffers, so ``model.save``, checkpoints and the numpy ``predict`` see every update;
after a load (new tensors) the buffers adopt the loaded values before the next update.

It computes what SB3's update computes to float32 rounding, not bit for bit (products and sums in another
order): tests/study/learn/test_numpy_update.py checks the gradients against torch's autograd and whole
updates against SB3's own ``train``. A run trained with it has its own bytes, so choosing it is an A/B
(docs/defaults.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from torch import nn


class UnsupportedNetworkError(TypeError):
    """A network this update does not implement (not SB3's MLP of Linear layers with ReLU, and tanh at the actor)."""


@dataclass
class _Layer:
    weight: np.ndarray  # (out, in), a view of FlatNetwork.values
    bias: np.ndarray  # (out,)
    weight_grad: np.ndarray
    bias_grad: np.ndarray


class FlatNetwork:
    """One torch module's parameters (and its Adam state) in contiguous float32 buffers, the module viewing them.

    ``values``, ``grads``, ``exp_avg`` and ``exp_avg_sq`` are flat; each parameter is a view of its slice, in the
    order of ``module.parameters()``, so a network and its target line up element for element.
    """

    def __init__(self, module: nn.Module, optimizer: th.optim.Optimizer | None = None) -> None:
        self.module = module
        self.optimizer = optimizer
        self.bind()

    def _parameters(self) -> list[nn.Parameter]:
        return list(self.module.parameters())

    def bound(self, module: nn.Module, optimizer: th.optim.Optimizer | None = None) -> bool:
        """Whether ``module`` (and ``optimizer``'s state) is this network's and still views these buffers: a loaded
        model has other modules, a loaded optimizer state other tensors."""
        if module is not self.module or optimizer is not self.optimizer:
            return False
        if self._first.data_ptr() != self.values.ctypes.data:
            return False
        if optimizer is None:
            return True
        average = optimizer.state.get(self._first, {}).get("exp_avg")
        return average is not None and average.data_ptr() == self.exp_avg.ctypes.data

    def bind(self) -> None:
        """Copy the module's parameters (and the optimizer's Adam state, if any) into fresh buffers and point the
        module's tensors (and the optimizer's state) at views of them."""
        parameters = self._parameters()
        sizes = [p.numel() for p in parameters]
        total = sum(sizes)
        self.values = np.empty(total, dtype=np.float32)
        self.grads = np.zeros(total, dtype=np.float32)
        self.exp_avg = np.zeros(total, dtype=np.float32)
        self.exp_avg_sq = np.zeros(total, dtype=np.float32)
        self.step = np.zeros((), dtype=np.float32)  # torch keeps Adam's step count as a float32 tensor
        views = {name: [] for name in ("values", "grads", "exp_avg", "exp_avg_sq")}
        offset = 0
        old_state = self.optimizer.state if self.optimizer is not None else {}
        for parameter, size in zip(parameters, sizes, strict=True):
            if parameter.dtype != th.float32 or parameter.device.type != "cpu":
                raise UnsupportedNetworkError(f"parameters must be float32 on the CPU, got {parameter.dtype} on "
                                              f"{parameter.device}")
            for name in views:
                views[name].append(getattr(self, name)[offset:offset + size].reshape(parameter.shape))
            views["values"][-1][...] = parameter.detach().numpy()
            state = old_state.get(parameter)
            if state:
                views["exp_avg"][-1][...] = state["exp_avg"].detach().numpy()
                views["exp_avg_sq"][-1][...] = state["exp_avg_sq"].detach().numpy()
                self.step[...] = float(state["step"])
            offset += size
        step = th.from_numpy(self.step)
        for index, parameter in enumerate(parameters):
            parameter.data = th.from_numpy(views["values"][index])
            if self.optimizer is not None:
                self.optimizer.state[parameter] = {"step": step, "exp_avg": th.from_numpy(views["exp_avg"][index]),
                                                   "exp_avg_sq": th.from_numpy(views["exp_avg_sq"][index])}
        self.parameter_views = views["values"]
        self.grad_views = views["grads"]
        self._first = parameters[0]
        self._layers: dict[int, list[_Layer]] = {}

    def layers(self, sequential: nn.Sequential) -> list[_Layer]:
        """The Linear layers of ``sequential`` (a submodule of this network) as views of the buffers."""
        if id(sequential) in self._layers:
            return self._layers[id(sequential)]
        index = {id(p): i for i, p in enumerate(self._parameters())}
        layers = []
        for child in sequential:
            if isinstance(child, nn.Linear):
                if child.bias is None:
                    raise UnsupportedNetworkError("Linear layers without a bias are not supported")
                w, b = index[id(child.weight)], index[id(child.bias)]
                layers.append(_Layer(self.parameter_views[w], self.parameter_views[b], self.grad_views[w],
                                     self.grad_views[b]))
        self._layers[id(sequential)] = layers
        return layers

    def adam(self, learning_rate: float, betas: tuple[float, float], eps: float) -> None:
        """One step of torch's Adam (no weight decay, no amsgrad) over the whole network, from ``grads``."""
        beta1, beta2 = betas
        self.step += 1
        step = float(self.step)
        # exp_avg.lerp_(grad, 1 - beta1): exp_avg + (1 - beta1) * (grad - exp_avg)
        self.exp_avg += np.float32(1 - beta1) * (self.grads - self.exp_avg)
        self.exp_avg_sq *= np.float32(beta2)
        self.exp_avg_sq += np.float32(1 - beta2) * self.grads * self.grads
        step_size = learning_rate / (1 - beta1 ** step)
        denominator = np.sqrt(self.exp_avg_sq)
        denominator /= np.float32((1 - beta2 ** step) ** 0.5)
        denominator += np.float32(eps)
        self.values -= np.float32(step_size) * (self.exp_avg / denominator)

    def soft_update_from(self, online: FlatNetwork, tau: float) -> None:
        """SB3's ``polyak_update``: this (a target network) times ``1 - tau``, plus ``tau`` times ``online``."""
        self.values *= np.float32(1 - tau)
        self.values += np.float32(tau) * online.values


def _check_mlp(sequential: nn.Sequential, output: type[nn.Module] | None) -> None:
    kinds = [type(child) for child in sequential]
    hidden = kinds[:-1] if output is not None else kinds
    ok = bool(hidden) and hidden[-1] is nn.Linear and all(
        kind is (nn.Linear if i % 2 == 0 else nn.ReLU) for i, kind in enumerate(hidden))
    if output is not None:
        ok = ok and kinds[-1] is output
    if not ok:
        raise UnsupportedNetworkError(f"the numpy update needs Linear layers with ReLU between them"
                                      f"{' and ' + output.__name__ + ' last' if output else ''}, got "
                                      f"{[kind.__name__ for kind in kinds]}")


def _forward(layers: list[_Layer], x: np.ndarray, squash: bool) -> tuple[np.ndarray, list[np.ndarray]]:
    """The MLP's output and each layer's input (the ReLU outputs: their sign is ReLU's derivative)."""
    inputs = []
    for index, layer in enumerate(layers):
        inputs.append(x)
        z = x @ layer.weight.T
        z += layer.bias
        if index < len(layers) - 1:
            np.maximum(z, 0, out=z)
        elif squash:
            np.tanh(z, out=z)
        x = z
    return x, inputs


def _backward(layers: list[_Layer], inputs: list[np.ndarray], grad_out: np.ndarray, *, param_grads: bool,
              input_columns: slice | None = None) -> np.ndarray | None:
    """Back through ``_forward``'s layers (grad_out: d loss / d the last layer's pre-activation): writes the
    parameters' gradients (``param_grads``) and returns d loss / d input[:, input_columns] (None: not needed)."""
    grad = grad_out
    for index in range(len(layers) - 1, -1, -1):
        layer, x = layers[index], inputs[index]
        if param_grads:
            np.matmul(grad.T, x, out=layer.weight_grad)
            np.sum(grad, axis=0, out=layer.bias_grad)
        if index > 0:
            grad = grad @ layer.weight
            grad *= x > 0  # ReLU's derivative: its output is positive exactly where its input was
        elif input_columns is not None:
            return grad @ layer.weight[:, input_columns]
    return None


def sample(buffer, batch_size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, Any]:
    """A minibatch as numpy arrays: observations, actions, next observations, rewards, dones, discounts (None:
    gamma). SB3's plain ``ReplayBuffer`` is read directly, with ``sample``'s own draws from numpy's global
    generator (the same transitions, without the copies into torch tensors); any other buffer (SB3's n-step
    one) through its own ``sample``."""
    if type(buffer) is ReplayBuffer and not buffer.optimize_memory_usage:
        upper = buffer.buffer_size if buffer.full else buffer.pos
        rows = np.random.randint(0, upper, size=batch_size)
        envs = np.random.randint(0, high=buffer.n_envs, size=(len(rows),))
        dones = (buffer.dones[rows, envs] * (1 - buffer.timeouts[rows, envs])).reshape(-1, 1)
        return (buffer.observations[rows, envs, :], buffer.actions[rows, envs, :],
                buffer.next_observations[rows, envs, :], buffer.rewards[rows, envs].reshape(-1, 1), dones, None)
    data = buffer.sample(batch_size)
    discounts = getattr(data, "discounts", None)
    return (data.observations.numpy(), data.actions.numpy(), data.next_observations.numpy(), data.rewards.numpy(),
            data.dones.numpy(), None if discounts is None else discounts.numpy())


def actor_loss_gradient(q1: list[_Layer], observations: np.ndarray, policy_actions: np.ndarray,
                        bc_alpha: float | None) -> np.ndarray:
    """The actor loss's gradient with respect to the actor's (squashed) actions.

    DDPG's and TD3's loss ``-mean(Q1(s, a))``; with ``bc_alpha``, TD3+BC's ``-alpha mean(Q1) / mean|Q1| +
    mean(a^2)`` (mean|Q1| held constant, as TD3+BC detaches it; the mean of ``a^2`` over batch and action
    dimensions, as ``F.mse_loss`` takes it, with the behaviour action 0).
    """
    q_values, inputs = _forward(q1, np.concatenate([observations, policy_actions], axis=1), squash=False)
    weight = 1.0
    if bc_alpha is not None:
        weight = bc_alpha / max(float(np.mean(np.abs(q_values))), 1e-6)
    # d/dQ1 = -weight / batch, back through Q1 to its action inputs
    grad_q = np.full((len(observations), 1), -weight / len(observations), dtype=np.float32)
    grad_actions = _backward(q1, inputs, grad_q, param_grads=False, input_columns=slice(observations.shape[1], None))
    if bc_alpha is not None:
        grad_actions += policy_actions * np.float32(2.0 / policy_actions.size)
    return grad_actions


class NumpyUpdate:
    """Mixin for SB3's TD3 and DDPG (TD3 with one critic, no delay and no target noise): ``train`` in numpy."""

    _flat: dict[str, FlatNetwork] | None = None
    critic_burn_in = 0
    bc_alpha: float | None = None
    """``train.bc_alpha``: None, DDPG's and TD3's actor loss ``-Q``; a number alpha, TD3+BC's loss (Fujimoto and Gu
    2021) with action 0 as the behaviour: ``-alpha Q / mean|Q| + mean(a^2)``, so a correction grows only as far as
    the critic's gain outweighs it (for the residual approach, action 0 is the follower's command)."""
    """Agent steps after ``learning_starts`` in which only the critic (and its target) update (``train.critic_burn_in``;
    an instance attribute where set, so a saved model keeps it)."""

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_flat"]

    def _setup_model(self) -> None:
        super()._setup_model()
        pass_mode_changes_only(self.policy)

    def _bind_flat(self) -> dict[str, FlatNetwork]:
        flat = self._flat
        policy = self.policy
        modules = {"actor": (policy.actor, policy.actor.optimizer), "actor_target": (policy.actor_target, None),
                   "critic": (policy.critic, policy.critic.optimizer), "critic_target": (policy.critic_target, None)}
        if flat is None or not all(flat[name].bound(*pair) for name, pair in modules.items()):
            _check_mlp(policy.actor.mu, nn.Tanh)
            for q_network in policy.critic.q_networks:
                _check_mlp(q_network, None)
            flat = {name: FlatNetwork(*pair) for name, pair in modules.items()}
            self._flat = flat
        return flat

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        if self._vec_normalize_env is not None:
            raise UnsupportedNetworkError("the numpy update reads the replay buffer unnormalised: no VecNormalize")
        flat = self._bind_flat()
        policy = self.policy
        self._update_learning_rate([policy.actor.optimizer, policy.critic.optimizer])
        actor_group = policy.actor.optimizer.param_groups[0]
        critic_group = policy.critic.optimizer.param_groups[0]
        actor = flat["actor"].layers(policy.actor.mu)
        actor_target = flat["actor_target"].layers(policy.actor_target.mu)
        critics = [flat["critic"].layers(q) for q in policy.critic.q_networks]
        critic_targets = [flat["critic_target"].layers(q) for q in policy.critic_target.q_networks]
        # During the critic's burn-in (train.critic_burn_in) the actor and its target hold; the critic's target moves.
        # Without one, every call updates the actor as SB3's train does (whatever num_timesteps says).
        actor_trains = self.critic_burn_in == 0 or self.num_timesteps >= self.learning_starts + self.critic_burn_in
        for _ in range(gradient_steps):
            self._n_updates += 1
            observations, actions, next_observations, rewards, dones, discounts = sample(self.replay_buffer,
                                                                                         batch_size)
            if discounts is None:
                discounts = np.float32(self.gamma)

            next_actions, _ = _forward(actor_target, next_observations, squash=True)
            if self.target_policy_noise > 0:
                noise = th.empty(actions.shape).normal_(0, self.target_policy_noise)
                noise = noise.clamp(-self.target_noise_clip, self.target_noise_clip).numpy()
                next_actions = np.clip(next_actions + noise, -1, 1)
            next_input = np.concatenate([next_observations, next_actions], axis=1)
            next_q = np.min(np.concatenate([_forward(q, next_input, squash=False)[0] for q in critic_targets],
                                           axis=1), axis=1, keepdims=True)
            target_q = rewards + (1 - dones) * discounts * next_q

            # critic loss: sum over critics of mean((Q - target)^2); d/dQ = 2 (Q - target) / batch
            critic_input = np.concatenate([observations, actions], axis=1)
            for q in critics:
                value, inputs = _forward(q, critic_input, squash=False)
                value -= target_q
                value *= np.float32(2.0 / len(value))
                _backward(q, inputs, value, param_grads=True)
            flat["critic"].adam(critic_group["lr"], critic_group["betas"], critic_group["eps"])

            if self._n_updates % self.policy_delay == 0 and actor_trains:
                policy_actions, actor_inputs = _forward(actor, observations, squash=True)
                grad_actions = actor_loss_gradient(critics[0], observations, policy_actions, self.bc_alpha)
                grad_actions *= 1 - policy_actions * policy_actions  # tanh's derivative
                _backward(actor, actor_inputs, grad_actions, param_grads=True)
                flat["actor"].adam(actor_group["lr"], actor_group["betas"], actor_group["eps"])
                flat["actor_target"].soft_update_from(flat["actor"], self.tau)
            if self._n_updates % self.policy_delay == 0:
                flat["critic_target"].soft_update_from(flat["critic"], self.tau)
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")


def pass_mode_changes_only(policy: nn.Module) -> None:
    """Make the policy's ``set_training_mode`` a no-op where it would not change the mode.

    SB3's ``collect_rollouts`` switches the policy to evaluation mode on every call (every ``train_freq`` agent
    steps: 22,500 times in a zero stage), and SB3's ``train`` switches it back, but this module's ``train`` never
    does: every call after the first walks all modules for nothing (about 74 us each, 1.7 s of a zero stage). The
    actor, the critic and the policy (SB3's ``TD3Policy.set_training_mode`` sets these three; the targets stay
    in evaluation mode from construction) already in the asked mode: nothing to do. MLP policies have no
    dropout or batch norm, so the mode never changes a number either way.
    """
    switch = policy.set_training_mode

    def set_training_mode(mode: bool) -> None:
        if not (policy.training == mode and policy.actor.training == mode and policy.critic.training == mode):
            switch(mode)

    policy.set_training_mode = set_training_mode


_CLASSES: dict[type, type] = {}


def with_numpy_update(cls: type) -> type:
    """``cls`` (SB3's DDPG or TD3, or a subclass) with :class:`NumpyUpdate`'s ``train``; one class per ``cls``.

    The class keeps ``cls``'s ``algorithm_name``, so a saved model loads with ``cls`` (study.policy.algorithms).
    """
    from stable_baselines3 import TD3
    from stable_baselines3.sac import SAC

    if issubclass(cls, SAC) or not issubclass(cls, TD3):
        raise UnsupportedNetworkError(f"the numpy update implements DDPG and TD3, not {cls.__name__}")
    if cls not in _CLASSES:
        name = f"NumpyUpdate{cls.__name__}"
        _CLASSES[cls] = type(name, (NumpyUpdate, cls), {"__module__": __name__, "__qualname__": name,
                             "__doc__": f"{cls.__name__} with study.learn.numpy_update's gradient update."})
        globals()[name] = _CLASSES[cls]  # findable by name, as pickle looks a class up
    return _CLASSES[cls]
