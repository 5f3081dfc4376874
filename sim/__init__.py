"""SSL simulator on pymunk and the path-planning environment of the thesis.

Importing ``sim`` registers ``SSLPathPlanning-v0`` with gymnasium. The physics
modules (entities, field, geometry, robot, world, control, reward) and the
yardsticks built on them (arrival: the completion criterion; perception: the
vision noise model; limits: the robot's measured limits and envelope;
bangbang, follow: time-optimal plans and their follower; reachable: which
target states a plan can reach on the field; lower_bound: the bound no policy
beats) import neither gymnasium, nor the study's rewards, nor
stable-baselines3; only ``sim.env`` and the observation and action types it
composes (``sim.observation``, ``sim.action``: gymnasium's spaces) sit on
gymnasium, and they are loaded lazily by ``gym.make``; its options
(``sim.options``) are plain values.
"""

from gymnasium.envs.registration import register, registry

from sim.control import ControlParams, Motion, go_to_point, to_robot_command
from sim.entities import STOP, Ball, Command, Frame, Robot, Target
from sim.field import FIELDS, Field, get_field
from sim.reward import ReachPosition, RewardFunction, RewardResult
from sim.robot import OmniDrive, RobotSpec, wheel_speeds
from sim.world import World

ENV_ID = "SSLPathPlanning-v0"

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="sim.env:SSLPathPlanningEnv")

__all__ = [
    "ENV_ID",
    "FIELDS",
    "STOP",
    "Ball",
    "Command",
    "ControlParams",
    "Field",
    "Frame",
    "Motion",
    "OmniDrive",
    "ReachPosition",
    "RewardFunction",
    "RewardResult",
    "Robot",
    "RobotSpec",
    "Target",
    "World",
    "get_field",
    "go_to_point",
    "to_robot_command",
    "wheel_speeds",
]
