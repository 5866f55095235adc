"""A Gymnasium environment for learning exploration policies (``SpaceSweeping-v0``).

It lives in ``explorer/`` rather than ``sim/`` because its observation and
reward come from the voxel map, and ``sim/`` imports nothing of ``explorer/``.

- **Observation** (float32, 17 values), only what the robot has: the arm's
  joint readings (7) [rad], the finger's deflection readings (2) [rad] and
  magnitude (1) [rad], the contact flag (1), the position of the distal link
  relative to the target volume's centre (3) [m], and a summary of the map:
  the fractions of the target volume that are Empty, PossibleContact and
  Contact (3).
- **Action** (float32, 6 values in [-1, 1]): a bounded motion of the distal
  link over one step — a translation of up to ``max_translation`` [m] and a
  rotation vector of up to ``max_rotation`` [rad] — turned into a joint target
  by a damped least-squares step on the Jacobian, clipped to the joint limits,
  and tracked at the episode's speed limit for ``ticks_per_step`` control ticks.
  ``reset`` first brings the finger, pointing down, to 8 mm inside the middle
  of the target volume's top (the budget counts from there).
- **Reward**: ``localized_weight`` per voxel newly Contact plus
  ``emptied_weight`` per voxel newly Empty, minus ``collision_penalty`` per new
  rigid collision (counted by the simulator's monitor: a catastrophic event,
  reported so that a policy learns to avoid it).
- ``terminated`` when the target volume is resolved (no voxel Unexplored and
  no contact set open); ``truncated`` when the simulated budget is spent.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from explorer.exceptions import ResetNeededError
from explorer.map.voxel_map import State
from explorer.runtime.config import EpisodeConfig
from explorer.runtime.episode import EpisodeRuntime
from explorer.sweeping.detector import deflection_magnitude
from sim.control import JointPath

OBS_SIZE = 17


class SpaceSweepingEnv(gym.Env):
    """Explore an object by touch with the compliant finger (see the module doc).

    Args:
        config: the episode (object, budget [s], resolution, noise); its strategy is
            ignored. ``reset(options={"object": spec})`` changes the object.
        ticks_per_step: control ticks per action (at 240 Hz, 24 ticks = 0.1 s).
        max_translation: largest translation of the distal link per step [m].
        max_rotation: largest rotation of the distal link per step [rad].
        localized_weight, emptied_weight, collision_penalty: reward terms.
    """

    metadata = {"render_modes": []}  # noqa: RUF012 - Gymnasium's own attribute

    def __init__(
        self,
        config: EpisodeConfig | None = None,
        ticks_per_step: int = 24,
        max_translation: float = 0.004,
        max_rotation: float = 0.05,
        localized_weight: float = 1.0,
        emptied_weight: float = 1e-4,
        collision_penalty: float = 10.0,
    ) -> None:
        super().__init__()
        self.config = config or EpisodeConfig(budget=30.0)
        self.ticks_per_step = int(ticks_per_step)
        self.max_translation = float(max_translation)
        self.max_rotation = float(max_rotation)
        self.weights = (float(localized_weight), float(emptied_weight), float(collision_penalty))
        self.action_space = spaces.Box(-1.0, 1.0, shape=(6,), dtype=np.float32)
        high = np.array([2 * np.pi] * 7 + [np.pi] * 3 + [1.0] + [2.0] * 3 + [1.0] * 3)
        low = np.array([-2 * np.pi] * 7 + [-np.pi] * 2 + [0.0, 0.0] + [-2.0] * 3 + [0.0] * 3)
        self.observation_space = spaces.Box(
            low.astype(np.float32), high.astype(np.float32), dtype=np.float32
        )
        self._rt: EpisodeRuntime | None = None

    # -- Gymnasium API ------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Start an episode; ``seed`` seeds the sensor noise and everything else."""
        super().reset(seed=seed)
        cfg = self.config
        if seed is not None:
            cfg = replace(cfg, seed=int(seed))
        if options and "object" in options:
            cfg = replace(cfg, object=dict(options["object"]))
        self.config = cfg
        if self._rt is not None:
            self._rt.close()
        self._rt = EpisodeRuntime(cfg)
        self._obs = self._rt.first
        self._contact = False
        self._approach()
        self._t0 = self._rt.world.time
        self._counts = self._rt.map.counts()
        self._collisions = self._rt.world.rigid_collision_count
        return self._observation(), {"target_lo": self._rt.target_lo.tolist()}

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Apply one bounded finger motion; see the module doc."""
        rt = self._require()
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(6), -1.0, 1.0)
        q_target = self._joint_target(a)
        command: JointPath | None = JointPath(
            q_target[None, :], max_velocity=rt.context.max_joint_velocity
        )
        for _ in range(self.ticks_per_step):
            tick = rt.tick(command)
            command = None
            self._obs, self._contact = tick.obs, tick.in_contact
        counts = rt.map.counts()
        collisions = rt.world.rigid_collision_count
        w_loc, w_emp, w_col = self.weights
        reward = (
            w_loc * (counts[State.CONTACT] - self._counts[State.CONTACT])
            + w_emp * (counts[State.EMPTY] - self._counts[State.EMPTY])
            - w_col * (collisions - self._collisions)
        )
        self._counts, self._collisions = counts, collisions
        open_sets = rt.sweeper.stats()["contact_sets_open"]
        terminated = counts[State.UNEXPLORED] == 0 and open_sets == 0
        elapsed = rt.world.time - self._t0
        truncated = elapsed >= self.config.budget - 1e-9
        info = {"sim_time_s": elapsed, "rigid_collisions": collisions}
        return self._observation(), float(reward), bool(terminated), bool(truncated), info

    def close(self) -> None:
        """Release the simulator."""
        if self._rt is not None:
            self._rt.close()
            self._rt = None

    # -- internals ------------------------------------------------------------------------
    def _require(self) -> EpisodeRuntime:
        if self._rt is None:
            raise ResetNeededError("call reset() before step()")
        return self._rt

    def _approach(self) -> None:
        """Bring the finger, pointing down, into the middle of the target volume's top.

        The approach is part of ``reset``: the budget counts from its end. If the
        pose is out of reach the episode starts where the arm is.
        """
        rt = self._require()
        lo, hi = rt.target_lo, rt.target_hi
        goal = np.eye(4)
        goal[:3, :3] = np.diag([1.0, -1.0, -1.0])  # the finger's axis along -z
        half = float(rt.context.finger.distal.local_bounds()[1][2])  # half-length along z
        # the fingertip 8 mm inside the target volume's top (all the agent knows of the
        # object: a camera's box is 10-40 mm off it); held straight down, the finger
        # would not sense a push along its axis, so it goes no deeper blind
        goal[:3, 3] = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] + half - 0.008]
        ik = rt.kinematics.ik(rt.context.finger.DISTAL, goal, self._obs.q_arm)
        if not ik.success:
            return
        command: JointPath | None = JointPath(ik.q[None, :], max_velocity=0.6)
        for _ in range(round(10.0 / rt.options.time_step)):
            tick = rt.tick(command)
            command = None
            self._obs, self._contact = tick.obs, tick.in_contact
            if tick.path_done:
                break
        self._counts = rt.map.counts()

    def _joint_target(self, a: NDArray[np.float64]) -> NDArray[np.float64]:
        rt = self._require()
        ctx = rt.context
        q = np.asarray(self._obs.q_arm, dtype=np.float64)
        twist = np.concatenate([a[:3] * self.max_translation, a[3:] * self.max_rotation])
        J = rt.kinematics.frame_jacobian(ctx.finger.DISTAL, q, self._obs.finger_angles)[:, :7]
        dq = J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(6), twist)
        return np.clip(q + dq, ctx.q_lower, ctx.q_upper)

    def _observation(self) -> NDArray[np.float32]:
        rt = self._require()
        obs = self._obs
        poses = rt.kinematics.link_poses(obs.q_arm, obs.finger_angles)
        centre = 0.5 * (rt.target_lo + rt.target_hi)
        tip = poses[rt.context.finger.DISTAL][:3, 3] - centre
        total = float(np.prod(rt.map.grid.shape))
        c = self._counts
        summary = [
            c[State.EMPTY] / total,
            c[State.POSSIBLE_CONTACT] / total,
            c[State.CONTACT] / total,
        ]
        values = [
            *obs.q_arm,
            *obs.finger_angles,
            deflection_magnitude(obs.finger_angles),
            float(self._contact),
            *tip,
            *summary,
        ]
        return np.asarray(values, dtype=np.float32)


def register() -> None:
    """Register ``SpaceSweeping-v0`` with Gymnasium (idempotent)."""
    if "SpaceSweeping-v0" not in gym.registry:
        gym.register(id="SpaceSweeping-v0", entry_point="explorer.runtime.gym_env:SpaceSweepingEnv")
