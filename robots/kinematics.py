"""Pinocchio kinematics of the Panda + compliant finger (the generated URDF).

The configuration is ``q = (q_arm (7,), finger_angles (2,))`` in [rad]; the
finger angles are the *measured* deflections of the compliant joint. Every pose
is a 4x4 homogeneous matrix in the world frame (the Panda's base at the world
origin) with translations in [m].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from robots.exceptions import KinematicsError
from robots.finger import FingerSpec
from robots.poses import as_pose_fast
from robots.shapes import Shape
from robots.urdf import ARM_JOINTS, FLANGE_LINK, panda_finger_urdf

N_ARM = 7
N_FINGER = 2
#: The arm's ready pose [rad]: the episode starts here (the finger points straight down, its tip
#: about 0.48 m above the table), and the collision model's always-touching pairs are found here.
READY_Q: tuple[float, ...] = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)


@dataclass(frozen=True)
class IkOptions:
    """Options of :meth:`FingerArmKinematics.ik`.

    Attributes:
        position_tolerance: success bound on the position residual [m].
        rotation_tolerance: success bound on the rotation residual [rad].
        max_iterations: damped least-squares iterations per attempt.
        damping: Levenberg-Marquardt damping [dimensionless, on J J^T].
        max_step: largest joint step per iteration [rad].
        restarts: random restarts (seeded) after the attempt from ``q_seed``.
        seed: seed of the restart generator (results are deterministic).
        centring: gain [-] of a null-space pull towards the middle of the joint
            ranges, added to the first step of each attempt (``(mid - q) *
            centring / span`` projected onto the null space of the pose task), which
            is taken even from a seed already on the target: along a chain of
            poses, each seeded with the one before, the redundant joint then drifts
            away from its limits rather than into them. 0: none.
        world_error: measure the pose error in world axes (position difference and
            ``log3`` of the relative rotation, with the LOCAL_WORLD_ALIGNED Jacobian)
            instead of the SE(3) log in the target's frame. Both converge to the
            same poses; along long chains of poses they resolve the arm's
            redundancy differently, and the planar strategy's chains stay off the
            joint limits with this one (with the SE(3) log it lost 4 of the
            cylinder's 6 passes).

    """

    position_tolerance: float = 1e-6
    rotation_tolerance: float = 1e-5
    max_iterations: int = 200
    damping: float = 1e-6
    max_step: float = 0.2
    restarts: int = 10
    seed: int = 0
    centring: float = 0.0
    world_error: bool = False


@dataclass(frozen=True)
class IkResult:
    """Outcome of an inverse-kinematics query.

    Attributes:
        success: both residuals are within tolerance and ``q`` within limits.
        q: best arm configuration found (7,) [rad], always within joint limits.
        position_error: distance [m] between reached and target frame origins.
        rotation_error: angle [rad] of the rotation between reached and target.
        iterations: total iterations spent over all attempts.

    """

    success: bool
    q: NDArray[np.float64]
    position_error: float
    rotation_error: float
    iterations: int

    @property
    def residual(self) -> float:
        """``max(position_error [m], rotation_error [rad])`` (for quick checks)."""
        return max(self.position_error, self.rotation_error)


@dataclass(frozen=True)
class RigidBody:
    """A piece of rigid collision geometry: ``shape`` at ``pose`` in ``link``'s frame."""

    link: str
    shape: Shape
    pose: NDArray[np.float64] = field(repr=False)


class FingerArmKinematics:
    """Forward kinematics, Jacobians and IK of the Panda carrying the finger.

    Args:
        spec: the finger (default :class:`FingerSpec`); the URDF is generated for it.
        urdf_path: an already generated URDF for ``spec`` (skips generation).

    """

    def __init__(self, spec: FingerSpec | None = None, urdf_path: Path | None = None) -> None:
        self.spec = FingerSpec() if spec is None else spec
        self.urdf_path = panda_finger_urdf(self.spec) if urdf_path is None else Path(urdf_path)
        try:
            self.model = pin.buildModelFromUrdf(str(self.urdf_path))
        except Exception as exc:  # pinocchio raises plain RuntimeError/ValueError
            raise KinematicsError(f"Pinocchio cannot load {self.urdf_path}: {exc}") from exc
        names = list(self.model.names)[1:]
        expected = [*ARM_JOINTS, *self.spec.JOINTS]
        if names != expected:
            raise KinematicsError(f"unexpected joints in {self.urdf_path}: {names} != {expected}")
        self.data = self.model.createData()
        self._shape_frames: dict[str, int] = {}
        for link, pose in self.spec.shape_poses.items():
            fid = self.model.getFrameId(link)
            frame = self.model.frames[fid]
            placement = frame.placement * pin.SE3(np.array(pose))
            self._shape_frames[link] = self.model.addFrame(
                pin.Frame(f"{link}_shape", frame.parentJoint, fid, placement,
                          pin.FrameType.OP_FRAME)
            )
        self.data = self.model.createData()
        self._shape_items = tuple(self._shape_frames.items())
        self._link_frames = {
            name: self.model.getFrameId(name)
            for name in (*(f"panda_link{i}" for i in range(9)), *self.spec.shapes)
        }
        self.lower = np.array(self.model.lowerPositionLimit[:N_ARM])
        self.upper = np.array(self.model.upperPositionLimit[:N_ARM])
        self.finger_lower = np.array(self.model.lowerPositionLimit[N_ARM:])
        self.finger_upper = np.array(self.model.upperPositionLimit[N_ARM:])
        self._q = np.zeros(self.model.nq)

    # ------------------------------------------------------------------ forward kinematics
    def _set(self, q_arm: ArrayLike, finger_angles: ArrayLike | None) -> NDArray[np.float64]:
        q = self._q
        q[:N_ARM] = q_arm
        if finger_angles is None:
            q[N_ARM:] = 0.0
        else:
            q[N_ARM:] = finger_angles
        return q

    def link_poses(self, q_arm: ArrayLike, finger_angles: ArrayLike | None = None
                   ) -> dict[str, NDArray[np.float64]]:
        """World pose (4x4) of each finger link's **shape** frame.

        Args:
            q_arm: arm joint angles (7,) [rad].
            finger_angles: compliant-joint deflections (2,) [rad] (default zero).

        Returns:
            ``{FingerSpec.PROXIMAL: T, FingerSpec.DISTAL: T}``, fresh arrays.

        """
        q = self._set(q_arm, finger_angles)
        model, data = self.model, self.data  # called on every observation: fewer lookups
        pin.forwardKinematics(model, data, q)
        return {link: pin.updateFramePlacement(model, data, fid).homogeneous
                for link, fid in self._shape_items}

    def frame_poses(self, q_arm: ArrayLike, finger_angles: ArrayLike | None = None
                    ) -> dict[str, NDArray[np.float64]]:
        """World pose (4x4) of every link frame (``panda_link0..8`` and the finger links)."""
        q = self._set(q_arm, finger_angles)
        pin.forwardKinematics(self.model, self.data, q)
        return {
            name: pin.updateFramePlacement(self.model, self.data, fid).homogeneous
            for name, fid in self._link_frames.items()
        }

    def frame_jacobian(self, link: str, q_arm: ArrayLike,
                       finger_angles: ArrayLike | None = None) -> NDArray[np.float64]:
        """Jacobian (6, 9) of ``link``'s shape frame, columns ``(q_arm, finger_angles)``.

        Rows are the linear velocity [m/s] of the frame origin and the angular
        velocity [rad/s], both in world axes (Pinocchio's LOCAL_WORLD_ALIGNED).
        """
        fid = self._frame_id(link)
        q = self._set(q_arm, finger_angles)
        return pin.computeFrameJacobian(self.model, self.data, q, fid,
                                        pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).copy()

    def _frame_id(self, link: str) -> int:
        if link in self._shape_frames:
            return self._shape_frames[link]
        if link in self._link_frames:
            return self._link_frames[link]
        raise KinematicsError(
            f"unknown link {link!r}; known: {sorted({*self._shape_frames, *self._link_frames})}"
        )

    # ------------------------------------------------------------------ rigid geometry
    def rigid_bodies(self) -> list[RigidBody]:
        """Collision geometry of every rigid link (arm and proximal finger link).

        The arm is approximated by the spheres and cylinders of
        example-robot-data's ``panda_collision.urdf`` (conservative: they contain
        the arm's meshes); the proximal link is its :class:`FingerSpec` shape.
        """
        from robots.arm_geometry import panda_collision_bodies

        bodies = [RigidBody(link, shape, pose) for link, shape, pose in panda_collision_bodies()]
        bodies.append(RigidBody(self.spec.PROXIMAL, self.spec.proximal, self.spec.proximal_pose))
        return bodies

    def rigid_body_poses(self, q_arm: ArrayLike,
                         bodies: list[RigidBody] | None = None) -> list[NDArray[np.float64]]:
        """World pose (4x4) of each body of :meth:`rigid_bodies` (same order)."""
        return list(self.body_poser(self.rigid_bodies() if bodies is None else bodies)(q_arm))

    def body_poser(self, bodies: list[RigidBody]) -> Callable[[ArrayLike], NDArray[np.float64]]:
        """A function of the arm angles giving the world poses (n, 4, 4) of ``bodies``.

        Prepared once for a fixed list of bodies (the planners' clearance check poses
        them thousands of times per plan): the forward kinematics, the frames the
        bodies hang from, and one batched product; each pose is bit for bit
        ``frame_poses(q)[body.link] @ body.pose`` (tested). :meth:`rigid_body_poses`
        is it for a list made on the spot.
        """
        links = sorted({b.link for b in bodies})
        fids = [self._link_frames[name] for name in links]  # link frames, as frame_poses
        which = np.array([links.index(b.link) for b in bodies], dtype=np.intp)
        local = (np.stack([np.asarray(b.pose, dtype=np.float64) for b in bodies])
                 if bodies else np.zeros((0, 4, 4)))
        model, data = self.model, self.data
        frames = np.empty((len(fids), 4, 4))

        def poses(q_arm: ArrayLike) -> NDArray[np.float64]:
            pin.forwardKinematics(model, data, self._set(q_arm, None))
            for k, fid in enumerate(fids):
                frames[k] = pin.updateFramePlacement(model, data, fid).homogeneous
            return np.matmul(frames[which], local)

        return poses

    # ------------------------------------------------------------------ error bounds
    def position_error_bound(self, arm_joint_error: ArrayLike, finger_angle_error: ArrayLike
                             ) -> dict[str, float]:
        """Worst-case world displacement [m] of any point of each finger link's shape.

        Holds for every configuration when each arm joint reading is off by at
        most ``arm_joint_error`` [rad] (scalar or (7,)) and each finger angle by
        at most ``finger_angle_error`` [rad] (scalar or (2,)). A rotation by
        ``d`` about an axis through a joint moves a point at distance ``r``
        from the joint by ``2 r sin(d/2) <= r d``; errors of a chain add up
        (triangle inequality), and ``r`` is bounded by the sum of the link
        offsets from that joint outwards, which is configuration independent.
        """
        da = np.broadcast_to(np.abs(np.asarray(arm_joint_error, dtype=np.float64)), (N_ARM,))
        df = np.broadcast_to(np.abs(np.asarray(finger_angle_error, dtype=np.float64)),
                             (N_FINGER,))
        # Offsets between consecutive joint origins: joint i -> joint i+1, joint 7 -> flange.
        offsets = [float(np.linalg.norm(self.model.jointPlacements[i + 1].translation))
                   for i in range(1, N_ARM)]
        flange = self.model.frames[self.model.getFrameId(FLANGE_LINK)]
        offsets.append(float(np.linalg.norm(flange.placement.translation)))
        to_flange = np.cumsum(offsets[::-1])[::-1]  # from joint i (0-based) to the flange
        joint = np.asarray(self.spec.joint_offset)
        reach_prox = _max_distance(self.spec.proximal, self.spec.proximal_pose, np.zeros(3))
        reach_dist = _max_distance(self.spec.distal, self.spec.distal_pose, np.zeros(3))
        out = {
            self.spec.PROXIMAL: float(np.sum(da * (to_flange + reach_prox))),
            self.spec.DISTAL: float(
                np.sum(da * (to_flange + np.linalg.norm(joint) + reach_dist))
                + np.sum(df) * reach_dist
            ),
        }
        return out

    # ------------------------------------------------------------------ inverse kinematics
    def ik(self, link: str, target: ArrayLike, q_seed: ArrayLike,
           finger_angles: ArrayLike | None = None, options: IkOptions | None = None) -> IkResult:
        """Arm angles that put ``link``'s shape frame at ``target`` (world 4x4).

        Damped least squares on the SE(3) log error, projected onto the joint
        limits after every step; then seeded random restarts. The finger
        angles are held at ``finger_angles`` (default zero, i.e. undeflected).
        Returns the best attempt; ``success`` is False (never an exception)
        when the target is out of reach within the joint limits.
        """
        opts = IkOptions() if options is None else options
        fid = self._frame_id(link)
        T_target = pin.SE3(as_pose_fast(target, "ik target"))  # SE3 copies it
        q_seed = np.clip(np.asarray(q_seed, dtype=np.float64).reshape(N_ARM),
                         self.lower, self.upper)
        fa = np.zeros(N_FINGER) if finger_angles is None else np.asarray(finger_angles, float)
        rng = None  # made on the first restart: most queries need none
        best: tuple[float, NDArray, float, float] | None = None
        total = 0
        for attempt in range(opts.restarts + 1):
            if attempt == 0:
                q0 = q_seed
            else:
                rng = np.random.default_rng(opts.seed) if rng is None else rng
                q0 = rng.uniform(self.lower, self.upper)
            q, pe, re, it = self._dls(fid, T_target, q0, fa, opts)
            total += it
            score = pe + 0.1 * re
            if best is None or score < best[0]:
                best = (score, q, pe, re)
            if pe <= opts.position_tolerance and re <= opts.rotation_tolerance:
                break
        assert best is not None
        _, q, pe, re = best
        ok = pe <= opts.position_tolerance and re <= opts.rotation_tolerance
        return IkResult(bool(ok), q, pe, re, total)

    def _dls(self, fid: int, T_target: pin.SE3, q0: NDArray, fa: NDArray, opts: IkOptions
             ) -> tuple[NDArray[np.float64], float, float, int]:
        q = np.concatenate([q0, fa])
        pe = re = math.inf
        it = 0
        damped = opts.damping * np.eye(6)  # per solve: the same values, built once
        model, data = self.model, self.data
        target_t = T_target.translation  # a fresh copy per access: read once
        lower, upper = self.lower, self.upper
        for it in range(1, opts.max_iterations + 1):
            pin.forwardKinematics(model, data, q)
            current = pin.updateFramePlacement(model, data, fid)
            d = target_t - current.translation
            if opts.world_error:
                err = np.concatenate([d, pin.log3(T_target.rotation @ current.rotation.T)])
            else:
                to_target = current.actInv(T_target)
                err = pin.log6(to_target).vector  # in the local frame
            # np.linalg.norm of a vector is sqrt(x . x): the same float, a tenth of the time
            pe = math.sqrt(d.dot(d))
            r = err[3:]
            re = math.sqrt(r.dot(r))
            if pe <= opts.position_tolerance and re <= opts.rotation_tolerance and (
                    it > 1 or not opts.centring):  # a centring solve takes its first step
                break
            if opts.world_error:
                pin.computeJointJacobians(model, data, q)
                J = pin.getFrameJacobian(model, data, fid,
                                         pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:, :N_ARM]
            else:
                J = pin.computeFrameJacobian(model, data, q, fid,
                                             pin.ReferenceFrame.LOCAL)[:, :N_ARM]
                J = pin.Jlog6(to_target) @ J
            if it == 1 and opts.centring:
                Jp = J.T @ np.linalg.solve(J @ J.T + damped, np.eye(6))
                pull = (0.5 * (lower + upper) - q[:N_ARM]) * (opts.centring / (upper - lower))
                dq = Jp @ err + (np.eye(N_ARM) - Jp @ J) @ pull
            else:
                dq = J.T @ np.linalg.solve(J @ J.T + damped, err)
            step = float(np.max(np.abs(dq)))
            if step > opts.max_step:
                dq *= opts.max_step / step
            # np.clip's own checks cost more than the step: the same min(max()) floats
            q[:N_ARM] = np.minimum(np.maximum(q[:N_ARM] + dq, lower), upper)
        return q[:N_ARM].copy(), pe, re, it


def _max_distance(shape: Shape, pose: NDArray, point: NDArray) -> float:
    """Upper bound [m] on the distance from ``point`` to any point of ``shape`` at ``pose``."""
    lo, hi = shape.local_bounds()
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    world = corners @ pose[:3, :3].T + pose[:3, 3]
    return float(np.max(np.linalg.norm(world - point, axis=1)))
