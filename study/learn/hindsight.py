"""Hindsight relabelling: replay each episode again as if it had aimed at states it reached.

Andrychowicz et al. 2017 (HER), the "future" strategy, added at the end of
each episode rather than at sampling time (SB3's ``HerReplayBuffer`` needs
dict observations and a vectorised reward; ours is the stage's own design,
called on frames). For every transition of a finished episode,
``goals_per_transition`` times:

1. pick a control tick uniformly among this transition's ticks and the
   episode's later ones (``rng``, a generator of its own);
2. the robot's state there (position, heading, velocity) becomes the goal;
3. the transition is stored once more with the observations retargeted to
   that goal (``SSLPathPlanningEnv.retarget``, for the whole episode at once:
   ``retarget_many``) and the reward and termination
   the stage's design gives for it, tick by tick, exactly as the environment
   sums them over an action's ticks (``info["frames"]``);
4. the action is re-expressed for the goal where its meaning depends on the
   target: the control approach's actions as offsets from the target
   (``env.control_action_origin="target"``) become the offsets of the same
   intermediate target from the new goal (``SSLPathPlanningEnv.control_action``).
   A goal for which that offset lies outside the action box is skipped: no
   action would have driven the robot so. The direct approach's commands and
   field-coordinate control actions mean the same for every goal and stay.

A random target state with a non-zero velocity is a needle: exploration
almost never passes through 0.10 m of it within 0.20 m/s and 7.5 degrees, so
the success bonus is almost never seen and the thesis's planners did not
converge. Every relabelled goal is reached by construction, so each episode
teaches what arriving at a moving state is worth. The reward designs are
unchanged: the relabelled rewards are theirs.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback

from sim.entities import Frame, Target
from sim.env import SSLPathPlanningEnv
from sim.reward import summed_over_ticks

HINDSIGHT_STREAM = 3
"""Second word of the goal sampler's seed: ``default_rng([stage seed, HINDSIGHT_STREAM])``."""


class Transition(NamedTuple):
    """One stored step of the episode in progress."""

    observation: np.ndarray
    next_observation: np.ndarray
    action: np.ndarray
    frames: tuple[Frame, ...]
    """The true frame before the step, then after each of its ticks (``info["frames"]``)."""
    control_target: Target | None
    """The control approach's intermediate target (``info["control_target"]``); None for direct."""


def achieved_target(frame: Frame) -> Target:
    """The controlled robot's state in ``frame`` as a target: where it is, how it faces, how it moves."""
    robot = frame.blue[0]
    return Target(robot.x, robot.y, robot.theta, robot.v_x, robot.v_y)


class HindsightGoals(BaseCallback):
    """Adds ``goals_per_transition`` relabelled copies of each finished episode's transitions to the replay buffer.

    ``env`` is the (unwrapped) training environment: its reward object and its
    observation layout give the relabelled rewards and observations.
    """

    def __init__(self, env: SSLPathPlanningEnv, goals_per_transition: int, rng: np.random.Generator) -> None:
        super().__init__()
        if goals_per_transition < 1:
            raise ValueError(f"goals_per_transition must be at least 1, got {goals_per_transition}")
        if env.approach == "residual":
            # A residual action is a correction to the follower's command towards the episode's target, tick by
            # tick: towards another goal the follower commands otherwise, and no one held correction re-expresses it.
            raise ValueError("hindsight relabelling cannot re-express a residual correction for another goal; "
                             "set moving.hindsight_goals: 0 for residual stages")
        self.env = env
        self.goals_per_transition = goals_per_transition
        self.rng = rng
        self.added = 0
        self.skipped = 0
        """Goals dropped because the re-expressed action lies outside the action box."""
        self._relative_actions = env.approach == "control" and env.control_action_origin == "target"
        self._episode: list[Transition] = []

    def _on_step(self) -> bool:
        info = self.locals["infos"][0]
        done = bool(self.locals["dones"][0])
        observation = np.array(self.model._last_obs[0], dtype=np.float32)
        next_observation = info["terminal_observation"] if done else self.locals["new_obs"][0]
        action = np.array(self.locals["buffer_actions"][0], dtype=np.float32)
        self._episode.append(Transition(observation, np.array(next_observation, dtype=np.float32), action,
                                        info["frames"], info["control_target"]))
        if done:
            self._relabel(self._episode)
            self._episode = []
        return True

    def drop_episode(self) -> None:
        """Forget the episode in progress (a resumed run starts a fresh one)."""
        self._episode = []

    def relabelled(self, episode: list[Transition]) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float, bool]]:
        """The relabelled transitions of one episode: observation, next observation, action, reward, done."""
        ticks: list[Frame] = []  # every tick's frame after the start, in order
        first_tick: list[int] = []  # index in ticks of each transition's first tick
        for transition in episode:
            first_tick.append(len(ticks))
            ticks.extend(transition.frames[1:])
        reward = self.env.reward_function
        kept = []  # (observation, next observation, goal, action, reward, done), in the order the goals are drawn
        for index, (observation, next_observation, action, frames, control_target) in enumerate(episode):
            for _ in range(self.goals_per_transition):
                goal = achieved_target(ticks[int(self.rng.integers(first_tick[index], len(ticks)))])
                goal_action = action
                if self._relative_actions:
                    goal_action = self.env.control_action(control_target, goal)
                    if goal_action is None:
                        self.skipped += 1
                        continue
                total, terminated = summed_over_ticks(reward, frames, goal)
                kept.append((observation, next_observation, goal, goal_action, total, terminated))
        if not kept:
            return []
        # Every observation of the episode retargeted at once: retarget_many plans them together
        # (the plan features are most of relabelling's cost), with the values retarget gives one by one.
        goals = [goal for _, _, goal, _, _, _ in kept]
        retargeted = self.env.retarget_many([row[0] for row in kept] + [row[1] for row in kept], goals + goals)
        observations, next_observations = retargeted[:len(kept)], retargeted[len(kept):]
        return [(observations[i], next_observations[i], goal_action, total, terminated)
                for i, (_, _, _, goal_action, total, terminated) in enumerate(kept)]

    def _relabel(self, episode: list[Any]) -> None:
        rows = self.relabelled(episode)
        add_rows(self.model.replay_buffer, rows)
        self.added += len(rows)


def add_rows(buffer: Any, rows: list[tuple[np.ndarray, np.ndarray, np.ndarray, float, bool]]) -> None:
    """Store ``rows`` (observation, next observation, action, reward, done) in ``buffer`` in order, with no time-outs.

    The same bytes as one ``buffer.add`` per row: SB3's plain one-environment ``ReplayBuffer`` takes them as slices
    (wrapping at its end as ``add`` does); any other buffer row by row through its own ``add``.
    """
    if type(buffer) is not ReplayBuffer or buffer.optimize_memory_usage or buffer.n_envs != 1:
        for observation, next_observation, action, reward, done in rows:
            buffer.add(observation[None], next_observation[None], action[None], np.array([reward], dtype=np.float32),
                       np.array([done]), [{}])
        return
    if not rows:
        return
    observations = np.stack([row[0] for row in rows])
    next_observations = np.stack([row[1] for row in rows])
    actions = np.stack([row[2] for row in rows]).reshape(len(rows), buffer.action_dim)
    rewards = np.array([row[3] for row in rows], dtype=np.float32)
    dones = np.array([row[4] for row in rows])
    start = 0
    while start < len(rows):
        stop = start + min(buffer.buffer_size - buffer.pos, len(rows) - start)
        where = slice(buffer.pos, buffer.pos + stop - start)
        buffer.observations[where, 0] = observations[start:stop]
        buffer.next_observations[where, 0] = next_observations[start:stop]
        buffer.actions[where, 0] = actions[start:stop]
        buffer.rewards[where, 0] = rewards[start:stop]
        buffer.dones[where, 0] = dones[start:stop]
        if buffer.handle_timeout_termination:
            buffer.timeouts[where, 0] = False
        buffer.pos += stop - start
        if buffer.pos == buffer.buffer_size:
            buffer.full = True
            buffer.pos = 0
        start = stop
