"""Benchmark: simulated seconds per wall second for the arm + finger against a box.

Each step runs the physics (arm tracking a path, spring-damper finger,
contacts with a box and the table), the sensors (paper noise) and the
Pinocchio kinematics of the finger links from the readings, as one closed-loop
control tick would.
"""

from __future__ import annotations

import dataclasses
import platform
import time
from typing import Any

import numpy as np

from robots.finger import FingerSpec, deflection_angle
from robots.kinematics import READY_Q, FingerArmKinematics
from sim.control import JointPath
from sim.noise import NoiseModel
from sim.world import World, WorldOptions


def run_sim_benchmark(seconds: float = 20.0, seed: int = 0,
                      options: WorldOptions | None = None) -> dict[str, Any]:
    """Step the world for ``seconds`` [s] of simulated time; return a JSON-ready dict.

    ``options`` (default: the default world) get the paper's sensor noise.

    The finger sweeps back and forth across a box's side (in and out of
    contact) while the kinematics of every observation is evaluated. Keys:
    ``real_time_factor`` (simulated s per wall s), ``cpu_real_time_factor``
    (simulated s per s of this process's CPU time: steadier on a shared machine),
    ``cpu_time_s``, ``sim_time_s``,
    ``wall_time_s``, ``time_step_s``, ``steps``, ``contact_fraction`` (share of
    steps with the distal link touching the box), ``max_deflection_deg``,
    ``rigid_collisions``, ``setup_time_s``, ``physics_wall_time_s`` (of ``wall_time_s``,
    the time inside pybullet's ``stepSimulation``) and ``physics_ceiling_rtf`` (the
    simulated time over it: the real-time factor with sensing and kinematics free).
    """
    t_setup = time.perf_counter()
    kin = FingerArmKinematics()
    q0 = np.array(READY_Q)
    tip = kin.link_poses(q0)[FingerSpec.DISTAL][:3, 3]
    box = {"kind": "box", "size": [0.06, 0.1, float(tip[2]) - 0.01],
           "position": [float(tip[0]) + 0.05, float(tip[1])]}
    opts = dataclasses.replace(options or WorldOptions(), noise=NoiseModel.paper())
    world = World([box], opts, seed=seed)
    target = kin.link_poses(q0)[FingerSpec.DISTAL]
    target[0, 3] += 0.025  # 15 mm past the box face: deflects beyond the threshold
    press = kin.ik(FingerSpec.DISTAL, target, q0)
    if not press.success:  # pragma: no cover - fixed geometry
        raise RuntimeError(f"benchmark IK failed: residual {press.residual:.3g}")
    path = JointPath(np.array([press.q, q0]), max_velocity=0.1)
    setup = time.perf_counter() - t_setup

    dt = world.options.time_step
    n_steps = max(1, round(seconds / dt))
    in_contact = 0
    peak = 0.0
    t0, c0, p0 = time.perf_counter(), time.process_time(), world.physics_wall_time
    for _ in range(n_steps):
        obs = world.step(path if world.path_done else None)
        kin.link_poses(obs.q_arm, obs.finger_angles)
        peak = max(peak, deflection_angle(obs.finger_angles))
        in_contact += world.in_sensing_contact
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    physics = world.physics_wall_time - p0
    rigid = world.rigid_collision_count
    world.close()
    sim_time = n_steps * dt
    return {
        "benchmark": "sim",
        "real_time_factor": sim_time / wall,
        "sim_time_s": sim_time,
        "wall_time_s": wall,
        "cpu_real_time_factor": sim_time / cpu,
        "cpu_time_s": cpu,
        "time_step_s": dt,
        "steps": n_steps,
        "contact_fraction": in_contact / n_steps,
        "max_deflection_deg": float(np.degrees(peak)),
        "rigid_collisions": rigid,
        "setup_time_s": setup,
        "physics_wall_time_s": physics,
        "physics_ceiling_rtf": sim_time / physics if physics > 0 else None,
        "seed": seed,
        "python": platform.python_version(),
    }


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(run_sim_benchmark()))
