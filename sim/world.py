"""The pybullet world: Panda + compliant finger, a table at z = 0, static objects.

One :class:`World` owns one pybullet physics client. ``step(command)``
advances one fixed time step and returns an :class:`Observation` holding only
sensor readings (encoders and the finger deflection, with noise). Ground truth
(true joint states, contacts, rigid-collision events) is available through
separate, clearly named members for metrics and tests; the agent must not read it.

The compliant joint is a spring-damper: its two revolute joints have their
motors disabled and receive ``tau = -K theta - D theta_dot`` every step. The arm
tracks the reference of a :class:`~sim.control.PathFollower` with pybullet's
position motors at the Panda's effort limits.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet as pb
from numpy.typing import NDArray

from robots.urdf import ARM_JOINTS, KNUCKLE_LINK, panda_finger_urdf
from sim.control import JointPath, JointSetpoint, PathFollower
from sim.noise import UniformStream
from sim.objects import PlacedObject, check_clear_of, collision_margin, create_object
from sim.observation import Observation
from sim.world_options import WorldOptions

#: Observed bound [m] on how far the distal link penetrates an object at the default
#: settings (800 solver iterations, contact ERP 0.8, 4 sub-steps; ``explorer bench
#: sinking``) while the deflection is within the joint limits: slow presses and pushes
#: 0-0.08 mm (0.52 mm as a tip jammed by friction slips); without sub-steps, 0.68 mm on
#: the box's top edge in a single-step impact; with them, up to 0.22 mm into convex
#: meshes and 0.28 mm into a box's corner over the shipped strategies' episodes, of
#: which the objects' skin (``sim.world_options.OBJECT_SKIN``) takes 0.1 mm.
#: With pybullet's 50 iterations the tilted push sank up to 7.7 mm. Past the limits the
#: arm pushes the finger rigidly (an END_STOP_LINK rigid collision) and penetration can
#: be deeper. The sweeper's margin must cover this tolerance.
CONTACT_PENETRATION_TOLERANCE = 0.6e-3
TABLE_NAME = "table"
#: Half extents [m] of the table slab; its top face is the plane z = 0.
TABLE_HALF_EXTENTS = (2.0, 2.0, 0.05)
#: Stiffness [N m/rad] and damping [N m s/rad] of the finger's end stops beyond the joint
#: limits (20x the default joint stiffness; stable for time steps up to about 1/240 s).
END_STOP_STIFFNESS = 2.0
END_STOP_DAMPING = 4e-3
#: ``RigidCollision.link`` of a distal-link contact while the finger is past its joint
#: limits: the compliance is used up, so the contact is as catastrophic as a rigid one.
END_STOP_LINK = "finger_end_stop"
_END_STOP = -100


@dataclass(frozen=True)
class RigidCollision:
    """Ground truth: a rigid link (arm or proximal link) began touching the table or an object.

    Attributes:
        t: simulation time [s] of the first contact step.
        link: the robot link (``panda_link0..8``, ``finger_proximal``), or
            ``END_STOP_LINK`` for a distal contact pressed past the joint limits.
        other: ``"table"`` or the object's name.
        depth: penetration [m] at onset (>= 0).

    """

    t: float
    link: str
    other: str
    depth: float


class World:
    """A deterministic pybullet world for one finger-on-arm episode.

    Args:
        objects: object specs (DESIGN.md's form; see :mod:`sim.objects`).
        options: world options.
        seed: seed of the sensor noise (see :meth:`reset`).

    Raises:
        ObjectSpecError, ObjectPlacementError: an object cannot be built or placed.

    Attributes:
        rigid_collisions: ground truth, since reset: each rigid link's first touch.
        max_sensing_penetration: ground truth, since reset: the deepest [m] the
            sensing links reached into an object's true solid within the joint
            limits (pybullet's depth less the object's skin, see
            :func:`~sim.objects.collision_margin`). Read every step from closest-point
            queries as well as from the contact points, so that a link that gets
            into an object without a contact is counted too.
        max_sensing_sinking: ground truth, since reset: the same into pybullet's
            collision surface (the solver's sinking, which the skin takes).

    """

    def __init__(self, objects: Sequence[Mapping[str, Any]] = (),
                 options: WorldOptions | None = None, seed: int = 0) -> None:
        self.options = WorldOptions() if options is None else options
        opts = self.options
        self.spec = opts.finger
        self._cid = pb.connect(pb.GUI if opts.gui else pb.DIRECT)
        try:
            self._setup(objects)
        except BaseException:
            self.close()
            raise
        self.reset(seed)

    # ------------------------------------------------------------------ construction
    def _setup(self, objects: Sequence[Mapping[str, Any]]) -> None:
        opts, cid = self.options, self._cid
        pb.setTimeStep(opts.time_step, physicsClientId=cid)
        pb.setGravity(0.0, 0.0, -opts.gravity, physicsClientId=cid)
        pb.setPhysicsEngineParameter(deterministicOverlappingPairs=1,
                                     numSolverIterations=opts.solver_iterations,
                                     numSubSteps=opts.sub_steps, physicsClientId=cid)
        if opts.contact_erp is not None:
            pb.setPhysicsEngineParameter(contactERP=opts.contact_erp, physicsClientId=cid)
        if opts.engine:
            pb.setPhysicsEngineParameter(**dict(opts.engine), physicsClientId=cid)
        # A thin slab rather than an infinite plane: the plane's AABB would overlap every
        # link and cost a narrow-phase test per link and step.
        table_col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=TABLE_HALF_EXTENTS,
                                            physicsClientId=cid)
        self.table = pb.createMultiBody(0.0, table_col, basePosition=[0.0, 0.0,
                                                                      -TABLE_HALF_EXTENTS[2]],
                                        physicsClientId=cid)
        flags = pb.URDF_USE_INERTIA_FROM_FILE
        if not opts.gui:
            flags |= pb.URDF_IGNORE_VISUAL_SHAPES
        self.robot = pb.loadURDF(str(panda_finger_urdf(self.spec)), useFixedBase=True,
                                 flags=flags, physicsClientId=cid)
        info = [pb.getJointInfo(self.robot, i, physicsClientId=cid)
                for i in range(pb.getNumJoints(self.robot, physicsClientId=cid))]
        by_joint = {row[1].decode(): row[0] for row in info}
        self.link_names: dict[int, str] = {-1: "panda_link0"}
        self.link_names.update({row[0]: row[12].decode() for row in info})
        self._arm = [by_joint[j] for j in ARM_JOINTS]
        self._finger = [by_joint[j] for j in self.spec.JOINTS]
        self._all = self._arm + self._finger
        self._efforts = [opts.arm_effort_scale * info[j][10] for j in self._arm]
        self._finger_lo = [lim[0] for lim in self.spec.joint_limits]
        self._finger_hi = [lim[1] for lim in self.spec.joint_limits]
        self._kp = [self.options.position_gain] * 7
        noise = self.options.noise
        self._bound = [noise.arm_joint_bound] * 7 + [noise.finger_angle_bound] * 2
        self._noisy = any(b > 0.0 for b in self._bound)
        self._kd = [self.options.velocity_gain] * 7
        self._dt = opts.time_step
        self._rate = noise.sample_rate
        self._dropout = noise.dropout_probability
        self.arm_lower = np.array([info[j][8] for j in self._arm])
        self.arm_upper = np.array([info[j][9] for j in self._arm])
        self._sensing = {i for i, n in self.link_names.items()
                         if n in (*self.spec.SENSING_LINKS, KNUCKLE_LINK)}
        for link in self.link_names:
            pb.changeDynamics(self.robot, link, linearDamping=0.0, angularDamping=0.0,
                              lateralFriction=self.options.friction, physicsClientId=cid)
        for j in self._finger:
            pb.changeDynamics(self.robot, j, jointDamping=0.0, physicsClientId=cid)
        q0 = np.asarray(self.options.q_start, dtype=np.float64)
        for j, v in zip(self._all, [*q0, 0.0, 0.0], strict=True):
            pb.resetJointState(self.robot, j, v, 0.0, physicsClientId=cid)
        self.objects: list[PlacedObject] = []
        for spec in objects:
            obj = create_object(spec, cid, opts.object_skin)
            pb.changeDynamics(obj.body, -1, lateralFriction=self.options.friction,
                              physicsClientId=cid)
            check_clear_of(obj, self.robot, cid)
            self.objects.append(obj)
        self._names = {self.table: TABLE_NAME, **{o.body: o.name for o in self.objects}}
        # depths are measured from the true surfaces, not pybullet's inflated mesh ones
        self._inflation = {o.body: collision_margin(o) for o in self.objects}
        bodies = [(self.table, -1), *((o.body, -1) for o in self.objects),
                  *((self.robot, link) for link in self.link_names)]
        if opts.contact_stiffness is not None:
            for body, link in bodies:
                pb.changeDynamics(body, link, contactStiffness=opts.contact_stiffness,
                                  contactDamping=opts.contact_damping, physicsClientId=cid)
        self._state0 = pb.saveState(physicsClientId=cid)

    # ------------------------------------------------------------------ episode
    def reset(self, seed: int | None = None) -> Observation:
        """Restore the start state (arm at ``q_start``, finger straight, time 0).

        Args:
            seed: reseeds the sensor noise; None keeps the current generator.

        """
        cid = self._cid
        pb.restoreState(self._state0, physicsClientId=cid)
        pb.setJointMotorControlArray(self.robot, self._finger, pb.VELOCITY_CONTROL,
                                     forces=[0.0, 0.0], physicsClientId=cid)
        if seed is not None or not hasattr(self, "_rng"):
            self._rng = np.random.default_rng(seed)
            self._uniform = UniformStream(self._rng)
        self._steps = 0
        self._physics_s = 0.0
        q0 = np.asarray(self.options.q_start, dtype=np.float64)
        self._follower = PathFollower(q0)
        self._q_cmd = q0.tolist()  # the arm's motor target (commanded())
        self._active: set[tuple[int, int]] = set()
        self.rigid_collisions: list[RigidCollision] = []
        self.max_sensing_penetration = 0.0
        self.max_sensing_sinking = 0.0
        self.in_sensing_contact = False
        self._read_state()
        rate = self.options.noise.sample_rate
        self._next_sample = 0.0 if rate is None else 1.0 / rate
        self._obs = self._sample(force=True)
        return self._obs

    @property
    def client(self) -> int:
        """The pybullet physics client id of this world (for queries on its bodies)."""
        return self._cid

    @property
    def time(self) -> float:
        """Simulation time [s] since reset."""
        return self._steps * self.options.time_step

    @property
    def physics_wall_time(self) -> float:
        """Wall time [s] spent inside pybullet's ``stepSimulation`` since reset.

        What the simulator itself costs: the ceiling of any loop's real-time factor on
        this machine is ``time / physics_wall_time``.
        """
        return self._physics_s

    @property
    def path_done(self) -> bool:
        """True when the arm's reference has reached the last commanded waypoint."""
        return self._follower.done(self.time)

    def commanded(self) -> NDArray[np.float64]:
        """The arm's commanded joint reference [rad] now: the controller's own, not a sensor.

        What the arm was last told to be at (a real Panda reports it as ``q_d``); beside the
        measured angles it gives the arm's tracking error: the target the last step sent
        to the arm's motors.
        """
        return np.array(self._q_cmd)

    @property
    def rigid_collision_count(self) -> int:
        """Number of rigid-collision events since reset (ground truth)."""
        return len(self.rigid_collisions)

    def step(self, command: JointPath | JointSetpoint | None = None) -> Observation:
        """Advance one time step; a ``command`` replaces the path being followed.

        A :class:`~sim.control.JointSetpoint` streams the reference instead (one per
        tick, from a closed-loop controller). Returns the latest sensor reading (held
        between samples and on dropouts).
        """
        cid, dt, robot = self._cid, self._dt, self.robot
        if isinstance(command, JointSetpoint):
            self._follower.set_setpoint(command, self.time, dt, self.arm_lower, self.arm_upper)
        elif command is not None:
            self._follower.set_path(command, self.time, self.arm_lower, self.arm_upper)
        q_ref, qd_ref = self._follower.reference_lists(self._steps * dt + dt)
        self._q_cmd = q_ref
        pb.setJointMotorControlArray(
            robot, self._arm, pb.POSITION_CONTROL, targetPositions=q_ref,
            targetVelocities=qd_ref, forces=self._efforts,
            positionGains=self._kp, velocityGains=self._kd, physicsClientId=cid)
        pb.setJointMotorControlArray(robot, self._finger, pb.TORQUE_CONTROL,
                                     forces=self._finger_torques(), physicsClientId=cid)
        t0 = time.perf_counter()
        pb.stepSimulation(physicsClientId=cid)
        self._physics_s += time.perf_counter() - t0
        self._steps += 1
        self._read_state()
        self._monitor()
        self._obs = self._sample()
        return self._obs

    def _finger_torques(self) -> list[float]:
        """Spring-damper torques [N m] of the two compliant axes, end stops included."""
        # Unrolled scalar maths on Python floats: two joints, every step.
        k, c = self.spec.stiffness, self.spec.damping
        (ax, ay), (vx, vy) = self._fq, self._fqd
        (lo_x, lo_y), (hi_x, hi_y) = self._finger_lo, self._finger_hi
        tx = -k * ax - c * vx
        ty = -k * ay - c * vy
        # End stops: pybullet's URDF limits are soft, so add a stiff spring past them.
        if not lo_x <= ax <= hi_x:
            tx -= END_STOP_STIFFNESS * (ax - min(max(ax, lo_x), hi_x)) + END_STOP_DAMPING * vx
        if not lo_y <= ay <= hi_y:
            ty -= END_STOP_STIFFNESS * (ay - min(max(ay, lo_y), hi_y)) + END_STOP_DAMPING * vy
        return [tx, ty]

    def run(self, command: JointPath, max_time: float = math.inf) -> Observation:
        """Step until ``command``'s path is done (or ``max_time`` [s] more has passed)."""
        obs = self.step(command)
        end = self.time + max_time
        while not self.path_done and self.time < end:
            obs = self.step()
        return obs

    # ------------------------------------------------------------------ sensors
    def _read_state(self) -> None:
        states = pb.getJointStates(self.robot, self._all, physicsClientId=self._cid)
        # Python floats: the per-step maths below is cheaper on them than on numpy arrays.
        self._q = [s[0] for s in states]
        fx, fy = states[7], states[8]
        self._fq = (fx[0], fy[0])  # finger angles [rad] and rates [rad/s], as floats
        self._fqd = (fx[1], fy[1])

    def _sample(self, force: bool = False) -> Observation:
        if not force:
            if self._rate is not None:
                if self._steps * self._dt + 1e-12 < self._next_sample:
                    return self._obs
                self._next_sample += 1.0 / self._rate
            if self._dropout > 0.0 and self._uniform.random() < self._dropout:
                return self._obs
        if self._noisy:  # q + bound * u: the same float operations as in numpy
            reading = np.array([q + b * u for q, b, u in
                                zip(self._q, self._bound, self._uniform.symmetric(9), strict=True)])
        else:
            reading = np.array(self._q)
        reading.setflags(write=False)  # and so are its views
        return Observation(self._steps * self._dt, reading[:7], reading[7:])

    # ------------------------------------------------------------------ ground truth
    def true_state(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Ground truth ``(q_arm (7,), finger_angles (2,))`` [rad] (metrics and tests only)."""
        return np.array(self._q[:7]), np.array(self._q[7:])

    def _monitor(self) -> None:
        # Every step, from pybullet's contact manifolds (already computed by the step,
        # so the query is cheap): a contact lasting a single step is not missed.
        self.in_sensing_contact = False
        (ax, ay), lo, hi = self._fq, self._finger_lo, self._finger_hi
        at_stop = not (lo[0] <= ax <= hi[0] and lo[1] <= ay <= hi[1])
        if not at_stop:
            self._closest_depths()
        points = pb.getContactPoints(bodyA=self.robot, physicsClientId=self._cid)
        if not points:
            if self._active:
                self._active = set()
            return
        active: set[tuple[int, int]] = set()
        for p in points:
            other, link, depth = p[2], p[3], self._true_depth(p)
            if other not in self._names:
                continue
            if link in self._sensing:
                self.in_sensing_contact = True
                if not at_stop:
                    self.max_sensing_penetration = max(self.max_sensing_penetration, depth)
                    self.max_sensing_sinking = max(self.max_sensing_sinking, -p[8])
                    continue
                link = _END_STOP  # pressed past the limit: the finger is rigid now
            if link == -1 and other == self.table:
                continue  # the base stands on the table
            key = (link, other)
            if key not in active and key not in self._active:
                self.rigid_collisions.append(RigidCollision(
                    self.time, END_STOP_LINK if link == _END_STOP else self.link_names[link],
                    self._names[other], max(depth, 0.0)))
            active.add(key)
        self._active = active

    def _closest_depths(self) -> None:
        # The contact manifold can miss a link that got into an object (a triangle shell
        # once let one through 2.5 mm deep with no contact point): ask for overlaps too.
        for obj in self.objects:
            for p in pb.getClosestPoints(self.robot, obj.body, 0.0, physicsClientId=self._cid):
                if p[3] in self._sensing:
                    self.max_sensing_penetration = max(self.max_sensing_penetration,
                                                       self._true_depth(p))

    def _true_depth(self, point: tuple) -> float:
        """How far [m] a pybullet contact point reaches into the other body's true solid."""
        return -point[8] - self._inflation.get(point[2], 0.0)

    def sensing_contacts(self) -> list[tuple[str, NDArray[np.float64], float]]:
        """Ground truth contacts of the distal link: ``(other, world point [m], depth [m])``.

        ``depth`` is how far the link reaches into the object's true solid (pybullet's
        depth less :func:`~sim.objects.collision_margin`): negative when it touches
        only the margin of a mesh.
        """
        out = []
        for p in pb.getContactPoints(bodyA=self.robot, physicsClientId=self._cid):
            if p[3] in self._sensing and p[2] in self._names:
                out.append((self._names[p[2]], np.array(p[5]), self._true_depth(p)))
        return out

    def object_poses(self) -> list[NDArray[np.float64]]:
        """Read back each object's world pose (4x4) from pybullet (ground truth)."""
        out = []
        for obj in self.objects:
            pos, quat = pb.getBasePositionAndOrientation(obj.body, physicsClientId=self._cid)
            T = np.eye(4)
            T[:3, :3] = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
            T[:3, 3] = pos
            out.append(T)
        return out

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Disconnect the physics client (idempotent)."""
        if getattr(self, "_cid", -1) >= 0:
            try:
                pb.disconnect(physicsClientId=self._cid)
            except pb.error:
                pass
            self._cid = -1

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        self.close()
