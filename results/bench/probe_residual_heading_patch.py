"""Scratch: the residual's third value moves the follower's heading goal instead of adding to its omega; the
velocity corrections as before. Action 0 is still the follower exactly. HG_MODE=offset: the goal is the target
angle + value * HG_RANGE; HG_MODE=blend: the target angle + value * (the turn from it to the nearer end of the
line to the target). Patched before the probe forks."""
import math, os, sys
import study.dispatch; study.dispatch.impose()
import sim.action as action
from sim.geometry import smallest_angle_diff

HEADING_RANGE_RAD = float(os.environ.get("HG_RANGE", str(math.pi)))
MODE = os.environ.get("HG_MODE", "offset")

def offset_rad(value, robot, target):
    if MODE == "offset":
        return value * HEADING_RANGE_RAD
    travel = math.atan2(target.y - robot.y, target.x - robot.x)
    turn = math.remainder(travel - target.theta, math.pi)  # to the nearer end of the line, in [-pi/2, pi/2]
    return value * turn

def command(self, values, robot, control_target):
    assert control_target is not None
    offset = offset_rad(values[2], robot, control_target)
    goal = control_target if offset == 0.0 else control_target._replace(theta=control_target.theta + offset)
    proposal = self.proposal(robot, goal).tolist()
    corrected = [proposal[0] + self.scale * values[0], proposal[1] + self.scale * values[1], proposal[2]]
    limit = action.ACTION_LIMIT
    clipped = [-limit if v < -limit else min(v, limit) for v in corrected]
    return self.direct.command(clipped, robot, None)

action.ResidualAction.command = command
from study.tools import probe
sys.exit(probe.main(sys.argv[1:]))
