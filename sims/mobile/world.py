"""pymunk world used as the independent collision referee of Simulation 1.

The robot and the obstacles are KINEMATIC pymunk bodies with polygon shapes. Their motion is prescribed by
the simulation's own integrators (RK4 for the unicycle, closed form for the obstacles); each step hands
pymunk the chord velocities (p_{k+1} − p_k)/dt and (θ_{k+1} − θ_k)/dt, so pymunk's own position update
(explicit Euler, exact for a constant velocity over the step) moves every body exactly to its next sampled
pose before pymunk runs collision detection in the same ``Space.step``. Poses are then snapped to the sampled
values to keep float round-off from accumulating.

A contact is a collision: the ``begin`` callback of the robot–obstacle handler counts contact episodes per
obstacle, ``pre_solve`` marks every step in contact. Kinematic–kinematic pairs fire these callbacks but get
no collision response, which is what a referee needs. Obstacles share a non-colliding group, so only
robot–obstacle pairs are tested. Frames and units: world frame W, metres, radians, seconds.
"""

from __future__ import annotations

from collections.abc import Sequence

import pymunk

from runtime.barriers.barrier import Array

ROBOT_TYPE = 1
OBSTACLE_TYPE = 2
_OBSTACLE_GROUP = 1


class World:
    """pymunk Space holding the robot and the obstacles.

    Parameters
    ----------
    robot_shape : (N, 2) body-frame vertices of the robot [m]
    obstacle_shapes : sequence of (N, 2) body-frame vertices [m]
    """

    def __init__(self, robot_shape: Array, obstacle_shapes: Sequence[Array]) -> None:
        self.space = pymunk.Space()
        self.robot = self._add(robot_shape, ROBOT_TYPE, index=-1)
        self.obstacles = [self._add(v, OBSTACLE_TYPE, index=i) for i, v in enumerate(obstacle_shapes)]
        n = len(self.obstacles)
        self.contact_episodes = [0] * n  # begin events per obstacle
        self.contact_steps = [0] * n  # steps with a contact per obstacle
        self.first_contact_time: list[float | None] = [None] * n
        self.time = 0.0
        self._touching = [False] * n
        self.space.on_collision(ROBOT_TYPE, OBSTACLE_TYPE, begin=self._begin, pre_solve=self._pre_solve)

    def _add(self, verts: Array, ctype: int, index: int) -> pymunk.Body:
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        shape = pymunk.Poly(body, [tuple(map(float, v)) for v in verts], radius=0.0)
        shape.collision_type = ctype
        shape.index = index  # which obstacle a contact belongs to
        if ctype == OBSTACLE_TYPE:
            shape.filter = pymunk.ShapeFilter(group=_OBSTACLE_GROUP)
        self.space.add(body, shape)
        return body

    def _obstacle_index(self, arbiter: pymunk.Arbiter) -> int:
        a, b = arbiter.shapes
        return b.index if a.collision_type == ROBOT_TYPE else a.index

    def _begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        i = self._obstacle_index(arbiter)
        self.contact_episodes[i] += 1
        if self.first_contact_time[i] is None:
            self.first_contact_time[i] = self.time

    def _pre_solve(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        self._touching[self._obstacle_index(arbiter)] = True

    def reset(self, robot_pose: tuple[Array, float],
              obstacle_poses: Sequence[tuple[Array, float]]) -> list[bool]:
        """Place every body at its initial pose (position [m], heading [rad]); return initial contacts."""
        for body, (p, th) in zip([self.robot, *self.obstacles], [robot_pose, *obstacle_poses], strict=True):
            body.position = (float(p[0]), float(p[1]))
            body.angle = float(th)
            body.velocity = (0.0, 0.0)
            body.angular_velocity = 0.0
        self.space.step(1e-9)  # collision detection at t = 0 (bodies do not move at zero velocity)
        return self._close_step()

    def step(self, dt: float, robot_pose: tuple[Array, float],
             obstacle_poses: Sequence[tuple[Array, float]]) -> list[bool]:
        """Advance pymunk by dt [s] to the given next poses; return which obstacles touch the robot."""
        for body, (p, th) in zip([self.robot, *self.obstacles], [robot_pose, *obstacle_poses], strict=True):
            body.velocity = ((p[0] - body.position.x) / dt, (p[1] - body.position.y) / dt)
            body.angular_velocity = (th - body.angle) / dt
        self.time += dt
        self.space.step(dt)
        for body, (p, th) in zip([self.robot, *self.obstacles], [robot_pose, *obstacle_poses], strict=True):
            body.position = (float(p[0]), float(p[1]))
            body.angle = float(th)
        return self._close_step()

    def _close_step(self) -> list[bool]:
        touching = self._touching
        for i, t in enumerate(touching):
            self.contact_steps[i] += int(t)
        self._touching = [False] * len(touching)
        return touching

    @property
    def collided(self) -> bool:
        return any(self.contact_episodes)
