"""The pymunk world: field walls, robots and ball, stepped in fixed substeps.

Pure physics: it knows Frames and Commands, nothing of observations, rewards
or training. Same start frame and same commands give bit-identical frames:
``reset`` builds a fresh pymunk space, so no contact cache survives from an
earlier episode.

The space is built with pymunk's public API. The substep loop and the frame
read-out call Chipmunk through pymunk's own cffi binding (as ``pymunk.batch``
does): a pymunk property costs about 0.8 us against 0.2-0.4 us for the direct
call, and the loop makes eight such calls per robot per substep. The loop uses
no collision handlers or post-step callbacks, the only things pymunk's
``Space.step`` adds around ``cpSpaceStep``. pymunk is pinned to 7.x for this.

A world of one robot steps it in Python while it can touch nothing ("free
flight", ``sim.free_flight``): the same operations on the same doubles as
Chipmunk, so the same frames to the bit, without Chipmunk's calls; the bodies
in the space catch up before Chipmunk steps again (``free_flight=False``
always steps Chipmunk, for the tests that compare the two).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import pymunk
from pymunk._chipmunk_cffi import lib as _chipmunk

from sim.entities import STOP, Ball, Command, Frame, Robot
from sim.field import Field
from sim.free_flight import (
    CLEARANCE_SLACK_M,
    FAR_AWAY_M,
    Clearance,
    LeafBox,
    Segment,
    max_linear_acceleration_m_s2,
    reach_m,
)
from sim.geometry import wrap_angle
from sim.robot import OmniDrive, RobotSpec

BALL_RADIUS_M = 0.0215  # rSim: ball radius
BALL_MASS_KG = 0.043  # rSim: ball mass
BALL_ROLLING_DECELERATION_M_S2 = 0.3  # carpet rolling friction, grSim's order of magnitude
WALL_THICKNESS_M = 0.01
ROBOT_ELASTICITY = 0.2  # robots are hard but lossy
BALL_ELASTICITY = 0.6
WALL_ELASTICITY = 0.5
FRICTION = 0.3

SUBSTEP_S = 0.005  # rSim physics step
SUBSTEPS_PER_STEP = 5  # 5 x 5 ms = one 25 ms (40 Hz) environment step


def wall_segments(field: Field) -> list[Segment]:
    """The field's walls as segments: the four outer walls, then each goal's two sides and back."""
    hx, hy = field.wall_half_length_m, field.wall_half_width_m
    gx, gy, depth = field.half_length_m, field.goal_width_m / 2, field.goal_depth_m
    radius = WALL_THICKNESS_M / 2
    segments = [
        ((-hx, -hy), (hx, -hy)),
        ((hx, -hy), (hx, hy)),
        ((hx, hy), (-hx, hy)),
        ((-hx, hy), (-hx, -hy)),
    ]
    for side in (-1.0, 1.0):
        back = side * (gx + depth)
        segments += [
            ((side * gx, -gy), (back, -gy)),
            ((side * gx, gy), (back, gy)),
            ((back, -gy), (back, gy)),
        ]
    return [(a, b, radius) for a, b in segments]


class World:
    """A field with its walls and goals, ``n_blue`` + ``n_yellow`` robots and one ball.

    ``ball_collides=False`` turns the ball into a ghost that nothing bumps into,
    for the thesis's obstacle-free runs. ``free_flight`` (a world of one robot
    of at most four wheels only) steps the robot in Python while it can touch
    nothing, with the same frames (module docstring).
    """

    def __init__(
        self,
        field: Field,
        robot_spec: RobotSpec | None = None,
        n_blue: int = 1,
        n_yellow: int = 0,
        substep_s: float = SUBSTEP_S,
        substeps_per_step: int = SUBSTEPS_PER_STEP,
        ball_collides: bool = True,
        free_flight: bool = True,
    ) -> None:
        if n_blue < 1 or n_yellow < 0:
            raise ValueError(f"need n_blue >= 1 and n_yellow >= 0, got {n_blue} and {n_yellow}")
        if not substep_s > 0.0 or substeps_per_step < 1:
            raise ValueError("substep_s must be positive and substeps_per_step at least 1")
        self.field = field
        self.robot_spec = robot_spec or RobotSpec()
        self.n_blue = n_blue
        self.n_yellow = n_yellow
        self.substep_s = substep_s
        self.substeps_per_step = substeps_per_step
        self.ball_collides = ball_collides
        self.drive = OmniDrive(self.robot_spec)
        self.time_s = 0.0
        rows = self.drive.torque_rows
        # OmniDrive.acceleration is inlined in the substep loops for up to four wheels (a missing wheel's row is 0:
        # its torque never is the busiest); more go through the drive's own.
        self._torque_rows = tuple(v for row in (*rows, *[(0.0, 0.0, 0.0)] * (4 - len(rows))) for v in row)
        self._inline_drive = len(rows) <= 4
        self.free_flight = free_flight and self._inline_drive and n_blue + n_yellow == 1
        """Whether ``step`` flies the lone robot in Python when it can (False for more robots or wheels)."""
        self.free_flight_steps = 0
        """How many ``step`` calls were flown, for the tests and benchmarks."""
        self._clearance = Clearance(self.field, wall_segments(self.field))
        self._max_acceleration_m_s2 = max_linear_acceleration_m_s2(rows, self.robot_spec.motor_torque_limit_n_m)
        self._leaf_box = LeafBox(self.robot_spec.radius_m)
        self._robot: list[float] = []  # the lone robot: x, y, angle, v_x, v_y, omega, as Chipmunk has or will have them
        self._ball: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # x, y, v_x, v_y
        self._flown_substeps = 0  # substeps the space's bodies lag behind _robot and _ball
        self._reinsertion: tuple[float, float, float, float] | None = None  # the last in flight: x, y, v_x, v_y
        self._quiet_substeps = 0  # substeps stepped by Chipmunk since the last possible contact
        self._space: pymunk.Space
        self._robot_bodies: list[pymunk.Body] = []
        self._ball_body: pymunk.Body
        self._build_space()

    @property
    def step_s(self) -> float:
        """Duration of one ``step`` call."""
        return self.substep_s * self.substeps_per_step

    def _build_space(self) -> None:
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)  # seen from above; the carpet carries the weight
        self._add_walls(space)
        spec = self.robot_spec
        self._robot_bodies = []
        for _ in range(self.n_blue + self.n_yellow):
            body = pymunk.Body(spec.mass_kg, spec.body_inertia_kg_m2)
            shape = pymunk.Circle(body, spec.radius_m)
            shape.elasticity = ROBOT_ELASTICITY
            shape.friction = FRICTION
            space.add(body, shape)
            self._robot_bodies.append(body)
        ball_inertia = pymunk.moment_for_circle(BALL_MASS_KG, 0.0, BALL_RADIUS_M)
        self._ball_body = pymunk.Body(BALL_MASS_KG, ball_inertia)
        ball_shape = pymunk.Circle(self._ball_body, BALL_RADIUS_M)
        ball_shape.elasticity = BALL_ELASTICITY
        ball_shape.friction = FRICTION
        ball_shape.sensor = not self.ball_collides  # a sensor moves but touches nothing
        space.add(self._ball_body, ball_shape)
        self._space = space
        self._persistence = space.collision_persistence
        # the robot's shape went in at the origin, at rest; a new space caches no contact
        self._leaf_box.refit(0.0, 0.0, 0.0, 0.0)
        self._quiet_substeps = self._persistence
        self._flown_substeps = 0
        self._reinsertion = None

    def _add_walls(self, space: pymunk.Space) -> None:
        for a, b, radius in wall_segments(self.field):
            wall = pymunk.Segment(space.static_body, a, b, radius)
            wall.elasticity = WALL_ELASTICITY
            wall.friction = FRICTION
            space.add(wall)

    def reset(self, frame: Frame, rebuild: bool = True) -> Frame:
        """Start afresh from ``frame``: a new space, bodies placed, time set to the frame's.

        With ``rebuild=False`` the bodies are placed in the space as it is: the
        same motion for bodies that touch nothing (a body's integration reads
        only its own state), for callers that reset thousands of times
        (``sim.limits.measure_envelope``'s trials); a contact in progress would
        keep its cached impulses, so an episode always rebuilds.
        """
        if len(frame.blue) != self.n_blue or len(frame.yellow) != self.n_yellow:
            raise ValueError(
                f"frame has {len(frame.blue)} blue and {len(frame.yellow)} yellow robots; "
                f"this world has {self.n_blue} and {self.n_yellow}"
            )
        limit_x = self.field.wall_half_length_m
        limit_y = self.field.wall_half_width_m
        bodies = [*frame.blue, *frame.yellow, frame.ball]
        for body in bodies:
            if not (abs(body.x) < limit_x and abs(body.y) < limit_y):
                raise ValueError(f"{body!r} lies outside the field walls (|x| < {limit_x}, |y| < {limit_y})")
        if rebuild:
            self._build_space()
        else:
            self._catch_up()
        for body, robot in zip(self._robot_bodies, (*frame.blue, *frame.yellow)):
            body.position = (robot.x, robot.y)
            body.angle = robot.theta
            body.velocity = (robot.v_x, robot.v_y)
            body.angular_velocity = robot.v_theta
        self._ball_body.position = (frame.ball.x, frame.ball.y)
        self._ball_body.velocity = (frame.ball.v_x, frame.ball.v_y)
        self._space.reindex_shapes_for_body(self._ball_body)
        for body in self._robot_bodies:
            self._space.reindex_shapes_for_body(body)
        self.time_s = frame.time_s
        if self.free_flight:
            self._read_state()
            x, y, _, v_x, v_y, _ = self._robot
            self._leaf_box.update(x, y, v_x, v_y)  # as the reindex did
        return self.frame()

    def step(self, blue: Sequence[Command], yellow: Sequence[Command] = ()) -> Frame:
        """Advance one step (``substeps_per_step`` substeps) under robot-frame commands.

        Robots without a command (shorter sequences) are told to stand still.
        Each command is first capped to the wheels' top speed.
        """
        if len(blue) > self.n_blue or len(yellow) > self.n_yellow:
            raise ValueError(
                f"got {len(blue)} blue and {len(yellow)} yellow commands for "
                f"{self.n_blue} blue and {self.n_yellow} yellow robots"
            )
        limit = self.drive.limit_command
        commands = [limit(c) for c in blue]
        commands += [STOP] * (self.n_blue - len(blue))
        commands += [limit(c) for c in yellow]
        commands += [STOP] * (self.n_yellow - len(yellow))
        if self.free_flight:
            return self._step_one(commands[0])
        pairs = [(body._body, *command) for body, command in zip(self._robot_bodies, commands)]
        if not self._inline_drive:
            return self._step_with_drive(pairs)
        t0x, t0y, t0w, t1x, t1y, t1w, t2x, t2y, t2w, t3x, t3y, t3w = self._torque_rows
        torque_limit = self.robot_spec.motor_torque_limit_n_m
        mass = self.robot_spec.mass_kg
        inertia = self.robot_spec.body_inertia_kg_m2
        dt = self.substep_s
        space = self._space._space
        ball = self._ball_body._body
        get_velocity = _chipmunk.cpBodyGetVelocity
        get_angle = _chipmunk.cpBodyGetAngle
        get_angular_velocity = _chipmunk.cpBodyGetAngularVelocity
        set_force = _chipmunk.cpBodySetForce
        set_torque = _chipmunk.cpBodySetTorque
        space_step = _chipmunk.cpSpaceStep
        ball_speed_loss = BALL_ROLLING_DECELERATION_M_S2 * dt
        # Rolling friction only while the ball moves; a ball set rolling by a
        # contact in this step starts to slow down in the next one.
        ball_velocity = get_velocity(ball)
        ball_rolls = ball_velocity.x != 0.0 or ball_velocity.y != 0.0
        cos, sin, hypot = math.cos, math.sin, math.hypot
        for _ in range(self.substeps_per_step):
            for body, command_x, command_y, command_w in pairs:
                velocity = get_velocity(body)
                vx_field, vy_field = velocity.x, velocity.y
                theta = get_angle(body)
                c, s = cos(theta), sin(theta)
                a_x = (command_x - (c * vx_field + s * vy_field)) / dt
                a_y = (command_y - (c * vy_field - s * vx_field)) / dt
                alpha = (command_w - get_angular_velocity(body)) / dt
                busiest = abs(t0x * a_x + t0y * a_y + t0w * alpha)
                torque = abs(t1x * a_x + t1y * a_y + t1w * alpha)
                if torque > busiest:
                    busiest = torque
                torque = abs(t2x * a_x + t2y * a_y + t2w * alpha)
                if torque > busiest:
                    busiest = torque
                torque = abs(t3x * a_x + t3y * a_y + t3w * alpha)
                if torque > busiest:
                    busiest = torque
                if busiest > torque_limit:
                    scale = torque_limit / busiest
                    a_x, a_y, alpha = a_x * scale, a_y * scale, alpha * scale
                set_force(body, (mass * (c * a_x - s * a_y), mass * (s * a_x + c * a_y)))
                set_torque(body, inertia * alpha)
            space_step(space, dt)
            if ball_rolls:
                ball_velocity = get_velocity(ball)
                speed = hypot(ball_velocity.x, ball_velocity.y)
                if speed > 0.0:
                    keep = max(0.0, speed - ball_speed_loss) / speed
                    _chipmunk.cpBodySetVelocity(ball, (ball_velocity.x * keep, ball_velocity.y * keep))
        self.time_s += self.step_s
        return self.frame()

    def _step_one(self, command: Command) -> Frame:
        """``step`` for a world of one robot: flown in Python when it can touch nothing, else through Chipmunk.

        The Chipmunk loop is ``step``'s, for one body, and follows the robot's box in
        the broad phase (``LeafBox``) so that a later flight knows it.
        """
        command_x, command_y, command_w = command
        substeps = self.substeps_per_step
        clear = self._clear()
        if clear and self._quiet_substeps >= self._persistence and self._ball[2] == 0.0 and self._ball[3] == 0.0:
            # no contact now, none cached, and the ball's box in the broad phase stays put
            self._fly(command_x, command_y, command_w)
            self.free_flight_steps += 1
            self.time_s += self.step_s
            return self.frame()
        self._catch_up()
        t0x, t0y, t0w, t1x, t1y, t1w, t2x, t2y, t2w, t3x, t3y, t3w = self._torque_rows
        torque_limit = self.robot_spec.motor_torque_limit_n_m
        mass = self.robot_spec.mass_kg
        inertia = self.robot_spec.body_inertia_kg_m2
        dt = self.substep_s
        space = self._space._space
        body = self._robot_bodies[0]._body
        ball = self._ball_body._body
        get_position = _chipmunk.cpBodyGetPosition
        get_velocity = _chipmunk.cpBodyGetVelocity
        get_angle = _chipmunk.cpBodyGetAngle
        get_angular_velocity = _chipmunk.cpBodyGetAngularVelocity
        set_force = _chipmunk.cpBodySetForce
        set_torque = _chipmunk.cpBodySetTorque
        space_step = _chipmunk.cpSpaceStep
        leaf_box = self._leaf_box
        ball_speed_loss = BALL_ROLLING_DECELERATION_M_S2 * dt
        ball_rolls = self._ball[2] != 0.0 or self._ball[3] != 0.0
        cos, sin, hypot = math.cos, math.sin, math.hypot
        for _ in range(substeps):
            velocity = get_velocity(body)
            vx_field, vy_field = velocity.x, velocity.y
            theta = get_angle(body)
            c, s = cos(theta), sin(theta)
            a_x = (command_x - (c * vx_field + s * vy_field)) / dt
            a_y = (command_y - (c * vy_field - s * vx_field)) / dt
            alpha = (command_w - get_angular_velocity(body)) / dt
            busiest = abs(t0x * a_x + t0y * a_y + t0w * alpha)
            torque = abs(t1x * a_x + t1y * a_y + t1w * alpha)
            if torque > busiest:
                busiest = torque
            torque = abs(t2x * a_x + t2y * a_y + t2w * alpha)
            if torque > busiest:
                busiest = torque
            torque = abs(t3x * a_x + t3y * a_y + t3w * alpha)
            if torque > busiest:
                busiest = torque
            if busiest > torque_limit:
                scale = torque_limit / busiest
                a_x, a_y, alpha = a_x * scale, a_y * scale, alpha * scale
            set_force(body, (mass * (c * a_x - s * a_y), mass * (s * a_x + c * a_y)))
            set_torque(body, inertia * alpha)
            space_step(space, dt)
            position = get_position(body)  # where Chipmunk's broad phase saw the shape, moved with vx_field, vy_field
            leaf_box.update(position.x, position.y, vx_field, vy_field)
            if ball_rolls:
                ball_velocity = get_velocity(ball)
                speed = hypot(ball_velocity.x, ball_velocity.y)
                if speed > 0.0:
                    keep = max(0.0, speed - ball_speed_loss) / speed
                    _chipmunk.cpBodySetVelocity(ball, (ball_velocity.x * keep, ball_velocity.y * keep))
        self._quiet_substeps = self._quiet_substeps + substeps if clear else 0
        self.time_s += self.step_s
        self._read_state()
        return self.frame()

    def _clear(self) -> bool:
        """Whether no contact can happen in the coming step: the robot's reach short of every wall and of a
        colliding ball, which must be at rest and clear of the walls itself."""
        x, y, _, v_x, v_y, _ = self._robot
        reach = reach_m(math.hypot(v_x, v_y), self._max_acceleration_m_s2, self.substep_s, self.substeps_per_step)
        needed = self.robot_spec.radius_m + reach + CLEARANCE_SLACK_M
        if not self._clearance.gap_m(x, y) > needed:
            return False
        if not self.ball_collides:
            return True
        ball_x, ball_y, ball_v_x, ball_v_y = self._ball
        if ball_v_x != 0.0 or ball_v_y != 0.0:
            return False
        return (math.hypot(x - ball_x, y - ball_y) > needed + BALL_RADIUS_M
                and self._clearance.gap_m(ball_x, ball_y) > BALL_RADIUS_M + CLEARANCE_SLACK_M)

    def _fly(self, command_x: float, command_y: float, command_w: float) -> None:
        """One step of the lone robot in Python: per substep ``step``'s drive, then Chipmunk's
        ``cpBodyUpdatePosition`` and ``cpBodyUpdateVelocity`` (damping ``1.0 ** dt`` is 1.0, gravity 0)."""
        t0x, t0y, t0w, t1x, t1y, t1w, t2x, t2y, t2w, t3x, t3y, t3w = self._torque_rows
        torque_limit = self.robot_spec.motor_torque_limit_n_m
        mass = self.robot_spec.mass_kg
        inertia = self.robot_spec.body_inertia_kg_m2
        inverse_mass = 1.0 / mass  # Chipmunk's m_inv and i_inv: 1.0f / m
        inverse_inertia = 1.0 / inertia
        dt = self.substep_s
        leaf_box = self._leaf_box
        cos, sin = math.cos, math.sin
        x, y, theta, vx_field, vy_field, omega = self._robot
        for _ in range(self.substeps_per_step):
            c, s = cos(theta), sin(theta)
            a_x = (command_x - (c * vx_field + s * vy_field)) / dt
            a_y = (command_y - (c * vy_field - s * vx_field)) / dt
            alpha = (command_w - omega) / dt
            busiest = abs(t0x * a_x + t0y * a_y + t0w * alpha)
            torque = abs(t1x * a_x + t1y * a_y + t1w * alpha)
            if torque > busiest:
                busiest = torque
            torque = abs(t2x * a_x + t2y * a_y + t2w * alpha)
            if torque > busiest:
                busiest = torque
            torque = abs(t3x * a_x + t3y * a_y + t3w * alpha)
            if torque > busiest:
                busiest = torque
            if busiest > torque_limit:
                scale = torque_limit / busiest
                a_x, a_y, alpha = a_x * scale, a_y * scale, alpha * scale
            force_x, force_y = mass * (c * a_x - s * a_y), mass * (s * a_x + c * a_y)
            body_torque = inertia * alpha
            x = x + (vx_field + 0.0) * dt  # v_bias and w_bias are 0.0 without contacts
            y = y + (vy_field + 0.0) * dt
            theta = theta + (omega + 0.0) * dt
            if leaf_box.update(x, y, vx_field, vy_field):
                self._reinsertion = (x, y, vx_field, vy_field)
            vx_field = vx_field + (0.0 + force_x * inverse_mass) * dt
            vy_field = vy_field + (0.0 + force_y * inverse_mass) * dt
            omega = omega + body_torque * inverse_inertia * dt
        self._robot = [x, y, theta, vx_field, vy_field, omega]
        if self._flown_substeps == 0:
            ball_x, ball_y, ball_v_x, ball_v_y = self._ball  # at rest: one update gives what any number does
            self._ball = (ball_x + (ball_v_x + 0.0) * dt, ball_y + (ball_v_y + 0.0) * dt, ball_v_x + 0.0,
                          ball_v_y + 0.0)
        self._flown_substeps += self.substeps_per_step

    def _catch_up(self) -> None:
        """Give the space's bodies the flown state; first replay the flight's last reinsertion of the robot's
        shape in the broad phase (parked far away, reindexed, placed where it was reinserted, reindexed)."""
        if not self._flown_substeps:
            return
        space = self._space._space
        body = self._robot_bodies[0]._body
        set_position = _chipmunk.cpBodySetPosition
        set_velocity = _chipmunk.cpBodySetVelocity
        if self._reinsertion is not None:
            x, y, v_x, v_y = self._reinsertion
            set_position(body, (FAR_AWAY_M, FAR_AWAY_M))
            _chipmunk.cpSpaceReindexShapesForBody(space, body)
            set_position(body, (x, y))
            set_velocity(body, (v_x, v_y))
            _chipmunk.cpSpaceReindexShapesForBody(space, body)
            self._reinsertion = None
        x, y, theta, v_x, v_y, omega = self._robot
        set_position(body, (x, y))
        _chipmunk.cpBodySetAngle(body, theta)
        set_velocity(body, (v_x, v_y))
        _chipmunk.cpBodySetAngularVelocity(body, omega)
        ball = self._ball_body._body
        ball_x, ball_y, ball_v_x, ball_v_y = self._ball
        angle, spin = _chipmunk.cpBodyGetAngle(ball), _chipmunk.cpBodyGetAngularVelocity(ball)
        dt = self.substep_s
        for _ in range(self._flown_substeps):  # the ball may spin in place
            angle = angle + (spin + 0.0) * dt
            spin = spin + 0.0
        set_position(ball, (ball_x, ball_y))
        _chipmunk.cpBodySetAngle(ball, angle)
        set_velocity(ball, (ball_v_x, ball_v_y))
        _chipmunk.cpBodySetAngularVelocity(ball, spin)
        self._flown_substeps = 0

    def _read_state(self) -> None:
        """The lone robot's and the ball's state from the space."""
        body = self._robot_bodies[0]._body
        position = _chipmunk.cpBodyGetPosition(body)
        velocity = _chipmunk.cpBodyGetVelocity(body)
        self._robot = [position.x, position.y, _chipmunk.cpBodyGetAngle(body), velocity.x, velocity.y,
                       _chipmunk.cpBodyGetAngularVelocity(body)]
        ball = self._ball_body._body
        position = _chipmunk.cpBodyGetPosition(ball)
        velocity = _chipmunk.cpBodyGetVelocity(ball)
        self._ball = (position.x, position.y, velocity.x, velocity.y)

    def _step_with_drive(self, pairs: list[tuple]) -> Frame:
        """``step``'s substeps through ``OmniDrive.acceleration`` (robots of more than four wheels)."""
        mass = self.robot_spec.mass_kg
        inertia = self.robot_spec.body_inertia_kg_m2
        dt = self.substep_s
        space = self._space._space
        ball = self._ball_body._body
        ball_speed_loss = BALL_ROLLING_DECELERATION_M_S2 * dt
        ball_velocity = _chipmunk.cpBodyGetVelocity(ball)
        ball_rolls = ball_velocity.x != 0.0 or ball_velocity.y != 0.0
        for _ in range(self.substeps_per_step):
            for body, *command in pairs:
                velocity = _chipmunk.cpBodyGetVelocity(body)
                theta = _chipmunk.cpBodyGetAngle(body)
                c, s = math.cos(theta), math.sin(theta)
                a_x, a_y, alpha = self.drive.acceleration(
                    c * velocity.x + s * velocity.y, c * velocity.y - s * velocity.x,
                    _chipmunk.cpBodyGetAngularVelocity(body), Command(*command), dt)
                _chipmunk.cpBodySetForce(body, (mass * (c * a_x - s * a_y), mass * (s * a_x + c * a_y)))
                _chipmunk.cpBodySetTorque(body, inertia * alpha)
            _chipmunk.cpSpaceStep(space, dt)
            if ball_rolls:
                ball_velocity = _chipmunk.cpBodyGetVelocity(ball)
                speed = math.hypot(ball_velocity.x, ball_velocity.y)
                if speed > 0.0:
                    keep = max(0.0, speed - ball_speed_loss) / speed
                    _chipmunk.cpBodySetVelocity(ball, (ball_velocity.x * keep, ball_velocity.y * keep))
        self.time_s += self.step_s
        return self.frame()

    def frame(self) -> Frame:
        """The current snapshot of every body."""
        if self.free_flight:
            x, y, theta, v_x, v_y, omega = self._robot
            return Frame(self.time_s, Ball(*self._ball), (Robot(0, False, x, y, wrap_angle(theta), v_x, v_y, omega),), ())
        get_position = _chipmunk.cpBodyGetPosition
        get_velocity = _chipmunk.cpBodyGetVelocity
        robots = []
        n_blue = self.n_blue
        for index, body in enumerate(self._robot_bodies):
            pointer = body._body
            position = get_position(pointer)
            velocity = get_velocity(pointer)
            yellow = index >= n_blue
            robots.append(
                Robot(
                    index - n_blue if yellow else index,
                    yellow,
                    position.x,
                    position.y,
                    wrap_angle(_chipmunk.cpBodyGetAngle(pointer)),
                    velocity.x,
                    velocity.y,
                    _chipmunk.cpBodyGetAngularVelocity(pointer),
                )
            )
        ball = self._ball_body._body
        position = get_position(ball)
        velocity = get_velocity(ball)
        return Frame(
            self.time_s,
            Ball(position.x, position.y, velocity.x, velocity.y),
            tuple(robots[:n_blue]),
            tuple(robots[n_blue:]),
        )
