"""``study evaluate``: a trained model on the runs every planner is scored on (``study.scoring.evaluate``).

The one scoring module that reads a saved model: the no-RL, bang-bang and best
known planners' stages import ``study.scoring.evaluate`` alone, never the
policy package, torch or stable-baselines3.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sim.env import SSLPathPlanningEnv
from study import atomic
from study.config import StudyConfig
from study.errors import DamagedInputError, MissingInputError, StudyError
from study.policy.actor import NumpyActor
from study.policy.saved import UnreadableModel, read_actor
from study.scoring.evaluate import Policy, evaluate_policy, evaluation_env
from study.stage import Stage

TRAIN_OUTPUTS = "train"
"""The kind of ``study.learn.train``'s completion record (a name, not an import: scoring never imports learning)."""


class ModelMismatchError(StudyError, ValueError):
    """A model whose observation or action does not fit the stage's environment: the message names the fix."""


def model_policy(model_path: Path, fits: SSLPathPlanningEnv | None = None,
                 flags: str = "") -> tuple[Policy, str]:
    """The trained model's deterministic action, from its actor as the robot runs it (study/policy/actor.py); its algorithm
    (``algorithm_label``).

    The numpy forward pass gives SB3's ``predict(deterministic=True)`` to float32
    rounding at a few microseconds instead of 120-200. With ``fits``, a model
    whose observation or action shape differs from that environment's is
    refused before any run (``ModelMismatchError``); ``flags`` are the command's
    flags that chose the environment, for the message.
    """
    if not model_path.is_file():
        raise MissingInputError(f"{model_path} not found; run `study train` for this stage first")
    try:  # the actor straight from the zip, without torch and SB3 (study/policy/saved.py)
        saved = read_actor(model_path)
    except UnreadableModel:
        saved = None
    if saved is not None:
        if fits is not None:
            check_fits(model_path, saved.observation_shape, saved.action_shape, fits, flags)
        return _acting(saved.actor), algorithm_label(saved.algorithm_name, saved.bc_alpha)

    from study.policy.algorithms import load_model

    try:
        model = load_model(model_path)
    except Exception as error:  # noqa: BLE001 - SB3 raises several kinds for a damaged zip
        raise DamagedInputError(f"{model_path} is not a loadable stable-baselines3 model: {error}") from None
    if fits is not None:
        check_fits(model_path, model.observation_space.shape, model.action_space.shape, fits, flags)
    label = algorithm_label(model.algorithm_name, getattr(model, "bc_alpha", None))
    return _acting(NumpyActor.from_model(model)), label


def algorithm_label(name: str, bc_alpha: float | None) -> str:
    """What an evaluation records as a model's algorithm: ``train.algorithm``'s name, with ``+bc`` where its actor
    trained with TD3+BC's loss towards action 0 (``train.bc_alpha``), so the tables name the loss too."""
    return f"{name}+bc" if bc_alpha is not None else name


def _acting(actor: NumpyActor) -> Policy:
    def act(observation: np.ndarray, env: SSLPathPlanningEnv) -> np.ndarray:
        return actor(observation)

    return act


def trained_stage(model_path: Path) -> dict[str, Any] | None:
    """The stage a model was trained as, from the config.yaml ``study train`` wrote beside it (None if absent)."""
    try:
        stage = yaml.safe_load((model_path.parent / "config.yaml").read_text())["stage"]
        return {key: stage[key] for key in ("variant", "approach", "target_velocity", "seed")}
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return None


def check_fits(model_path: Path, observation_shape: tuple[int, ...], action_shape: tuple[int, ...],
               env: SSLPathPlanningEnv, flags: str) -> None:
    """Refuse a model whose observation or action shape is not ``env``'s, naming the flags that would fit."""
    expected = (env.observation_space.shape, env.action_space.shape)
    if (tuple(observation_shape), tuple(action_shape)) == expected:
        return
    shapes = (f"its observation has {observation_shape[0]} values and its action {action_shape[0]}, "
              f"the environment of {flags or 'this stage'} {expected[0][0]} and {expected[1][0]}")
    trained = trained_stage(model_path)
    if trained is None:
        raise ModelMismatchError(f"{model_path} does not fit this stage: {shapes}; evaluate it with the approach "
                                 "and target velocity it was trained with")
    trained_flags = f"--approach {trained['approach']} --target-velocity {trained['target_velocity']}"
    if trained_flags in flags:
        raise ModelMismatchError(f"{model_path} (approach {trained['approach']!r}) does not fit this stage: {shapes}; "
                                 "params.yaml's env or moving.plan_observation changed since it was trained: retrain it")
    raise ModelMismatchError(f"{model_path} was trained with approach {trained['approach']!r} and target velocity "
                             f"{trained['target_velocity']!r}: {shapes}; pass {trained_flags}")


def evaluate_stage(config: StudyConfig, stage: Stage, run_dir: Path) -> dict[str, Any]:
    """``study evaluate``: the trained model of ``stage`` in ``run_dir``."""
    flags = f"--approach {stage.approach} --target-velocity {stage.target_velocity}"
    if not (run_dir / "model.zip").is_file():
        raise MissingInputError(f"{run_dir / 'model.zip'} not found; run `study train` for this stage first")
    # the model must be the one its set recorded (dvc.yaml hands a Ray worker the model and the record alone)
    atomic.verify(run_dir, TRAIN_OUTPUTS, f"`study train --variant {stage.variant} {flags} --seed {stage.seed} "
                  f"--out {run_dir}`", only=["model.zip"])
    config = config.for_stage(stage.target_velocity, stage.approach)  # the residual approach's ticks per action
    env = evaluation_env(config, stage, stage.variant, stage.target_velocity, None)
    policy, algorithm = model_policy(run_dir / "model.zip", fits=env, flags=flags)
    label = {**vars(stage), "name": stage.name, "policy": "learned", "algorithm": algorithm}
    return evaluate_policy(config, stage, policy, run_dir, label, stage.kind("evaluate"), design=stage.variant)
