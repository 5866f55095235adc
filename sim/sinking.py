"""Benchmark: how far the distal link sinks into a rigid box top before the joint senses it.

The finger, tilted by ``tilt`` [rad] from straight down (about the world y axis),
starts a few mm above a box top; a streaming joint reference (the arm's IK along a
straight line, sampled every 0.5 mm and interpolated in time) drives the distal
link straight down, reaching ``speed`` well before the touch. Every step the true
penetration of the distal link into the box is read from pybullet
(``getClosestPoints``, the most negative distance: ground truth, for benchmarks and
tests only), and the true deflection of the compliant joint is compared with the
detection levels.

A tilted push bends the joint: the result is the penetration when the deflection
first reaches each level, and the deepest penetration before the last level. A
straight push (``tilt = 0``) passes through the joint and bends it hardly at all:
the result is the penetration after ``travel`` [m] of commanded motion past the
first touch, and the arm's tracking error [m] there.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import pybullet as pb
from numpy.typing import NDArray

from robots.finger import FingerSpec, deflection_angle
from robots.kinematics import READY_Q, FingerArmKinematics
from robots.poses import rotation_about
from sim.world import World, WorldOptions

#: Gap [m] between the finger's lowest point and the box top at the start, beyond the
#: ``START_RUN`` [s] of travel at full speed that lets the finger settle after the ramp.
START_GAP = 0.002
START_RUN = 0.25
#: Time [s] over which the reference accelerates to the push speed.
RAMP_TIME = 0.1
#: Time [s] the finger hangs still before the push (its gravity sag settles).
SETTLE_TIME = 0.3
#: Spacing [m] of the IK samples of the straight line.
SAMPLE_SPACING = 0.0005
#: Detection levels [deg] at which the penetration is recorded (the last one ends the push).
LEVELS_DEG = (8.0, 15.0)


class _LineReference:
    """A streaming reference for the arm: joint samples along a line.

    The samples, ``SAMPLE_SPACING`` apart, are followed at ``speed`` [m/s] after a
    ``RAMP_TIME`` of constant acceleration (a step in speed would swing the finger).
    """

    def __init__(self, samples: NDArray[np.float64], t0: float, speed: float) -> None:
        self._q, self._t0, self._v = samples, t0, speed
        self._end = (len(samples) - 1) * SAMPLE_SPACING

    def _distance(self, t: float) -> tuple[float, float]:
        tau = t - self._t0
        if tau <= 0.0:
            return 0.0, 0.0
        if tau < RAMP_TIME:
            return 0.5 * self._v / RAMP_TIME * tau * tau, self._v * tau / RAMP_TIME
        return self._v * (tau - 0.5 * RAMP_TIME), self._v

    def reference_lists(self, t: float) -> tuple[list[float], list[float]]:
        d, v = self._distance(t)
        s = d / SAMPLE_SPACING
        i = int(s)
        if i >= len(self._q) - 1:
            return self._q[-1].tolist(), [0.0] * 7
        dq = self._q[i + 1] - self._q[i]
        return (self._q[i] + (s - i) * dq).tolist(), (dq * (v / SAMPLE_SPACING)).tolist()

    def done(self, t: float) -> bool:
        return self._distance(t)[0] >= self._end


def _line_samples(
    kin: FingerArmKinematics, T0: NDArray[np.float64], q0: NDArray[np.float64], depth: float
) -> NDArray[np.float64]:
    """Arm angles that put the distal link at ``T0`` moved down by 0, 0.5 mm, ... ``depth``."""
    n = max(1, math.ceil(depth / SAMPLE_SPACING))
    out, q = [q0], q0
    for i in range(1, n + 1):
        T = T0.copy()
        T[2, 3] -= depth * i / n
        res = kin.ik(FingerSpec.DISTAL, T, q)
        if not res.success:  # pragma: no cover - fixed geometry
            raise RuntimeError(f"sinking benchmark IK failed: residual {res.residual:.3g}")
        out.append(q := res.q)
    return np.array(out)


def _start(
    kin: FingerArmKinematics, tilt: float, gap: float
) -> tuple[NDArray, NDArray, dict[str, Any]]:
    """Arm angles, distal pose and the box under the finger's lowest corner."""
    q_ready = np.array(READY_Q)
    T = kin.link_poses(q_ready)[FingerSpec.DISTAL]
    centre = T[:3, 3].copy()
    T[:3, :3] = rotation_about([0.0, 1.0, 0.0], tilt) @ T[:3, :3]
    res = kin.ik(FingerSpec.DISTAL, T, q_ready)
    if not res.success:  # pragma: no cover - fixed geometry
        raise RuntimeError(f"sinking benchmark IK failed: residual {res.residual:.3g}")
    half = np.array(kin.spec.distal.half_extents)  # type: ignore[attr-defined]
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    world_corners = centre + (signs * half) @ T[:3, :3].T
    low = world_corners[np.argmin(world_corners[:, 2])]
    top = float(low[2]) - gap
    box = {"kind": "box", "size": [0.1, 0.1, top], "position": [float(low[0]), float(low[1])]}
    return res.q, T, box


def _penetration(world: World, link: int, box: int) -> float:
    """Ground truth: how deep [m] the distal link is in the box (0 when apart)."""
    pts = pb.getClosestPoints(
        world.robot, box, 0.001, linkIndexA=link, physicsClientId=world.client
    )
    return max(0.0, -min((p[8] for p in pts), default=0.0))


def measure_sinking(
    options: WorldOptions | None = None,
    tilt: float = 0.35,
    speed: float = 0.01,
    travel: float = 0.01,
    max_push: float = 0.02,
) -> dict[str, Any]:
    """Push the tilted finger straight down onto a box top; measure how deep it sinks.

    Args:
        options: world options (``q_start`` is replaced by the start pose).
        tilt: the finger's tilt from straight down [rad].
        speed: commanded speed of the distal link [m/s].
        travel: commanded travel [m] past first touch at which a push that has not
            reached the last level (an axial one) is stopped and read.
        max_push: commanded travel [m] past the start gap at most.

    Returns:
        a JSON-ready dict: ``tilt_rad``, ``sinking_mm`` (penetration at each level of
        :data:`LEVELS_DEG`, None if not reached), ``max_sinking_mm`` (deepest
        penetration before the last level or the end of the push), ``travel_mm`` and
        ``deflection_deg`` (commanded travel past touch and deflection at the end),
        ``end_sinking_mm`` (penetration at the end), ``arm_lag_mm`` (distance of the
        undeflected distal link from its reference at the end), ``rigid_collisions``.

    """
    kin = FingerArmKinematics()
    gap = START_GAP + speed * (START_RUN + 0.5 * RAMP_TIME)
    q0, T0, box = _start(kin, tilt, gap)
    opts = dataclasses.replace(options or WorldOptions(), q_start=tuple(q0.tolist()))
    samples = _line_samples(kin, T0, q0, gap + max_push)
    with World([box], opts) as world:
        link = next(i for i, n in world.link_names.items() if n == FingerSpec.DISTAL)
        body = world.objects[0].body
        ref = _LineReference(samples, SETTLE_TIME, speed)
        world._follower = ref  # type: ignore[assignment]  # streamed, not a JointPath
        levels = [math.radians(d) for d in LEVELS_DEG]
        at_level: list[float | None] = [None] * len(levels)
        deepest = 0.0
        touch: float | None = None
        while not ref.done(world.time):
            world.step()
            depth = _penetration(world, link, body)
            if touch is None and depth > 0.0:
                touch = world.time
            deepest = max(deepest, depth)
            bend = deflection_angle(world.true_state()[1])
            for k, level in enumerate(levels):
                if at_level[k] is None and bend >= level:
                    at_level[k] = depth
            if at_level[-1] is not None:
                break
            if touch is not None and speed * (world.time - touch) >= travel:
                break
        q_arm, fingers = world.true_state()
        q_ref, _ = ref.reference_lists(world.time)
        lag = np.linalg.norm(
            kin.link_poses(q_arm)[FingerSpec.DISTAL][:3, 3]
            - kin.link_poses(np.array(q_ref))[FingerSpec.DISTAL][:3, 3]
        )
        return {
            "tilt_rad": tilt,
            "sinking_mm": {
                f"{d:g}deg": None if v is None else 1e3 * v
                for d, v in zip(LEVELS_DEG, at_level, strict=True)
            },
            "max_sinking_mm": 1e3 * deepest,
            "end_sinking_mm": 1e3 * depth,
            "travel_mm": None if touch is None else 1e3 * speed * (world.time - touch),
            "deflection_deg": math.degrees(deflection_angle(fingers)),
            "arm_lag_mm": 1e3 * float(lag),
            "rigid_collisions": world.rigid_collision_count,
        }


#: The settings :func:`run_sinking_benchmark` compares: name -> :class:`WorldOptions` fields.
#: ``pybullet_default`` is the world before solver settings were chosen (50 iterations,
#: pybullet's contact ERP); the default world is ``default``.
#: One step per time step (no sub-steps) unless a row says otherwise.
_NO_SUB_STEPS: dict[str, Any] = {"sub_steps": 0}
_LEGACY: tuple[tuple[str, dict[str, Any]], ...] = (
    ("pybullet_default", {"solver_iterations": 50, "contact_erp": None}),
    ("iterations_100", {"solver_iterations": 100, "contact_erp": None}),
    ("iterations_200", {"solver_iterations": 200, "contact_erp": None}),
    ("iterations_400", {"solver_iterations": 400, "contact_erp": None}),
    ("iterations_800", {"solver_iterations": 800, "contact_erp": None}),
    ("time_step_1/480", {"solver_iterations": 50, "contact_erp": None, "time_step": 1.0 / 480.0}),
    ("time_step_1/1000", {"solver_iterations": 50, "contact_erp": None, "time_step": 1.0 / 1000.0}),
    (
        "iterations_200_time_step_1/480",
        {"solver_iterations": 200, "contact_erp": None, "time_step": 1.0 / 480.0},
    ),
    ("sub_steps_4", {"solver_iterations": 50, "contact_erp": None, "sub_steps": 4}),
    (
        "contact_stiffness_1e6",
        {
            "solver_iterations": 50,
            "contact_erp": None,
            "contact_stiffness": 1e6,
            "contact_damping": 1e3,
        },
    ),
    (
        "contact_stiffness_1e7",
        {
            "solver_iterations": 50,
            "contact_erp": None,
            "contact_stiffness": 1e7,
            "contact_damping": 1e4,
        },
    ),
    ("arm_effort_0.5", {"solver_iterations": 50, "contact_erp": None, "arm_effort_scale": 0.5}),
    (
        "split_impulse",
        {"solver_iterations": 50, "contact_erp": None, "engine": (("useSplitImpulse", 1),)},
    ),
    (
        "dantzig_200",
        {
            "solver_iterations": 200,
            "contact_erp": None,
            "engine": (("constraintSolverType", pb.CONSTRAINT_SOLVER_LCP_DANTZIG),),
        },
    ),
    ("contact_erp_0.8", {"solver_iterations": 50, "contact_erp": 0.8}),
    ("iterations_200_contact_erp_0.8", {"solver_iterations": 200, "contact_erp": 0.8}),
    ("iterations_400_contact_erp_0.8", {"solver_iterations": 400, "contact_erp": 0.8}),
    ("iterations_800_contact_erp_0.8", {"solver_iterations": 800, "contact_erp": 0.8}),
    ("iterations_800_contact_erp_0.8_sub_steps_8", {"solver_iterations": 800,
                                                    "contact_erp": 0.8, "sub_steps": 8}),
    ("iterations_1600_contact_erp_0.8", {"solver_iterations": 1600, "contact_erp": 0.8}),
)
#: The settings ``explorer bench sinking`` tries: the rows above, then the default
#: (800 iterations, contact ERP 0.8, 4 sub-steps) and a variant.
SETTINGS: tuple[tuple[str, dict[str, Any]], ...] = (
    *((name, {**_NO_SUB_STEPS, **fields}) for name, fields in _LEGACY),
    ("default", {}),
    ("default_all_iterations", {"engine": (("solverResidualThreshold", 0.0),)}),
)


def _mm(value: float | None) -> float | None:
    return None if value is None else round(value, 3)


def sinking_row(name: str, fields: dict[str, Any], rtf_seconds: float = 10.0) -> dict[str, Any]:
    """One row of the table: the sinking of three pushes and the sim benchmark's speed."""
    from sim.bench import run_sim_benchmark

    options = WorldOptions(**fields)
    row: dict[str, Any] = {"setting": name, "options": {k: v for k, v in fields.items()}}
    for tilt in (0.35, 0.9):
        r = measure_sinking(options, tilt=tilt)
        row[f"tilt_{tilt:g}"] = {
            "at_8deg_mm": _mm(r["sinking_mm"]["8deg"]),
            "at_15deg_mm": _mm(r["sinking_mm"]["15deg"]),
            "max_mm": _mm(r["max_sinking_mm"]),
        }
    r = measure_sinking(options, tilt=0.0, travel=0.005)
    row["axial"] = {
        "max_mm": _mm(r["max_sinking_mm"]),
        "end_mm": _mm(r["end_sinking_mm"]),
        "deflection_deg": round(r["deflection_deg"], 2),
        "arm_lag_mm": round(r["arm_lag_mm"], 2),
    }
    t0 = time.perf_counter()
    sim = run_sim_benchmark(rtf_seconds, options=options)
    row["real_time_factor"] = round(sim["real_time_factor"], 2)
    row["cpu_real_time_factor"] = round(sim["cpu_real_time_factor"], 2)
    row["rtf_wall_s"] = round(time.perf_counter() - t0, 2)
    return row


def run_sinking_benchmark(
    settings: Sequence[tuple[str, dict[str, Any]]] = SETTINGS, rtf_seconds: float = 10.0
) -> dict[str, Any]:
    """Sinking [mm] of the standard pushes, and ``explorer bench sim``'s speed, per setting.

    Each row holds, for the finger tilted 0.35 and 0.9 rad, the penetration when the
    deflection first reaches 8 and 15 deg and the deepest before 15 deg; for the axial
    push, the deepest penetration over 5 mm of commanded travel past first touch and
    the deflection and arm tracking error there; and the real-time factor of
    :func:`sim.bench.run_sim_benchmark` over ``rtf_seconds`` of simulated time.
    """
    rows = [sinking_row(name, fields, rtf_seconds) for name, fields in settings]
    return {
        "benchmark": "sinking",
        "speed_mm_s": 10.0,
        "levels_deg": list(LEVELS_DEG),
        "rtf_sim_seconds": rtf_seconds,
        "rows": rows,
    }
