"""The deployed actor: a trained policy (DDPG, TD3, SAC) as a numpy forward pass, for the robot's computer.

SB3's ``predict`` costs 160-210 µs per action here (reference section 5),
mostly torch's per-call overhead on a tiny network; the same weights in numpy
take a few microseconds. ``NumpyActor.from_model`` copies the actor's weights
out of a stable-baselines3 DDPG, TD3 or SAC model; ``save``/``load`` keep them as an
``.npz`` that needs neither torch nor SB3.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


class NumpyActor:
    """ReLU hidden layers and a tanh output, then SB3's rescaling from [-1, 1] to the action box."""

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray]], low: np.ndarray, high: np.ndarray) -> None:
        if not layers:
            raise ValueError("an actor needs at least one layer")
        self.layers = [(np.ascontiguousarray(w, np.float32), np.ascontiguousarray(b, np.float32)) for w, b in layers]
        self.low = np.asarray(low, np.float32)
        self.high = np.asarray(high, np.float32)

    @classmethod
    def from_model(cls, model) -> NumpyActor:
        """The deterministic actor of an SB3 DDPG, TD3 or SAC model.

        DDPG and TD3: ``policy.actor.mu`` (Linear, ReLU, ..., Linear, Tanh).
        SAC: ``policy.actor.latent_pi`` (Linear, ReLU, ...) then the mean layer
        ``mu``; its deterministic action is tanh of the mean (the squashed
        Gaussian's mode), so the layout is the same.

        On the CPU the arrays are views of the torch parameters, not copies:
        the actor follows the model's in-place updates (optimiser steps,
        ``load_state_dict``) until the model replaces its parameter tensors.
        ``save`` writes the values of the moment.
        """
        import torch

        actor = model.policy.actor
        if isinstance(actor.mu, torch.nn.Linear):  # SAC: the mean head after the latent layers
            modules = [*actor.latent_pi, actor.mu]
        else:
            modules = list(actor.mu)
        linears = [m for m in modules if isinstance(m, torch.nn.Linear)]
        layers = [(m.weight.detach().cpu().numpy(), m.bias.detach().cpu().numpy()) for m in linears]
        space = model.action_space
        return cls(layers, space.low, space.high)

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        """The action for one observation, or one row of actions per row of a batch."""
        x = np.asarray(observation, np.float32)
        last = len(self.layers) - 1
        for index, (weight, bias) in enumerate(self.layers):
            x = x @ weight.T + bias
            x = np.tanh(x) if index == last else np.maximum(x, 0.0)
        return self.low + 0.5 * (x + 1.0) * (self.high - self.low)

    def save(self, path: Path | str) -> None:
        arrays = {f"w{i}": w for i, (w, _) in enumerate(self.layers)}
        arrays |= {f"b{i}": b for i, (_, b) in enumerate(self.layers)}
        np.savez(path, low=self.low, high=self.high, **arrays)

    @classmethod
    def load(cls, path: Path | str) -> NumpyActor:
        try:
            with np.load(path) as data:
                n = sum(1 for key in data.files if key.startswith("w"))
                layers = [(data[f"w{i}"], data[f"b{i}"]) for i in range(n)]
                return cls(layers, data["low"], data["high"])
        except (OSError, KeyError, ValueError) as error:
            raise ValueError(f"{path} is not a saved NumpyActor: {error}") from None
