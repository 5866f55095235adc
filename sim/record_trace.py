"""Record a snap-back trace: the finger slides off a box's edge and springs back through air.

The contact detector must not read a snap-back as contact: after a long
deflection is released, the measured angle stays above the contact threshold
for a few samples while the distal link swings through free space. This module
drives the arm through one such event and records what the sensors saw, with
ground truth beside it, for the detector's tests::

    python -m sim.record_trace tests/data/snapback_trace.csv

The motion, with a static box in front of the downward-pointing finger (faces
parallel to the link's, top edge below the distal link's centre, +y side face
flush with the link's +y face), every direction in the link's own frame:

1. press the distal link into the box's front face near its top edge, deep
   enough for a long deflection (about 27 deg, inside the joint limits);
2. slide along +y until the link slips past the box's vertical side edge: it
   snaps back through free space;
3. move back in -y so the link touches the box's side face briefly (a slow,
   real contact), then withdraw.

Columns: ``t`` [s] (observation stamp), ``finger_angle_x``, ``finger_angle_y``
[rad] (observed, with :meth:`NoiseModel.paper` noise), ``true_angle_x``,
``true_angle_y`` [rad] and ``in_contact`` (0/1): pybullet reports a contact
point of the distal link with the box at a distance of at most
``CONTACT_DISTANCE`` (ground truth, for tests only).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from robots.finger import FingerSpec, deflection_angle
from robots.kinematics import READY_Q, FingerArmKinematics
from sim.control import JointPath
from sim.noise import NoiseModel
from sim.world import World, WorldOptions

#: A manifold point of pybullet counts as touching within this distance [m]
#: (pybullet keeps points up to its contact threshold, a few mm, before they touch).
CONTACT_DISTANCE = 1e-4
#: Press depth [m] past the box's front face (the gap of 1 cm comes on top): about
#: 27.5 deg of deflection, just inside the 28.6 deg joint limit (past it the end stop
#: would make the contact rigid).
PRESS_DEPTH = 0.022
#: Lateral slide [m] along +y that carries the link past the box's side edge.
SLIDE = 0.04
#: How far [m] the link goes back into the box's side face in step 3.
RETOUCH_DEPTH = 0.016
COLUMNS = ("t", "finger_angle_x", "finger_angle_y", "true_angle_x", "true_angle_y",
           "in_contact")
COMMAND = "python -m sim.record_trace tests/data/snapback_trace.csv"


def _frame(kin: FingerArmKinematics) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                               NDArray[np.float64], float]:
    """Distal link centre [m], its horizontal x and y axes, and its yaw [rad] at READY_Q."""
    T = kin.link_poses(np.array(READY_Q))[FingerSpec.DISTAL]
    ex, ey = T[:3, 0].copy(), T[:3, 1].copy()
    ex[2] = ey[2] = 0.0  # the finger points straight down: already horizontal
    return T[:3, 3].copy(), ex, ey, math.atan2(T[1, 0], T[0, 0])


def _box(kin: FingerArmKinematics) -> dict[str, object]:
    """The box, its faces parallel to the link's (a corner met at an angle would be a ramp).

    Its front face is 1 cm ahead of the link's +x face; its +y side face is flush
    with the link's +y face; its top is 1 cm below the link's centre.
    """
    tip, ex, ey, yaw = _frame(kin)
    size = (0.06, 0.08, float(tip[2]) - 0.01)
    centre = tip + (0.01 + 0.01 + size[0] / 2) * ex + (0.01 - size[1] / 2) * ey
    return {"kind": "box", "size": list(size), "position": [float(centre[0]), float(centre[1])],
            "yaw": yaw}


def _waypoints(kin: FingerArmKinematics) -> list[tuple[NDArray[np.float64], float]]:
    """Arm configurations (with joint speed limits [rad/s]) for the three phases."""
    q = np.array(READY_Q)
    start = kin.link_poses(q)[FingerSpec.DISTAL]
    _, ex, ey, _ = _frame(kin)
    press = 0.01 + PRESS_DEPTH
    offsets = [  # of the undeflected distal link [m] along its x and y, joint speed [rad/s]
        ((press, 0.0), 0.1),  # press into the front face
        ((press, SLIDE), 0.1),  # slide off past the side edge
        ((press, 0.02 - RETOUCH_DEPTH), 0.1),  # into the side face
        ((press, SLIDE), 0.1),  # withdraw
    ]
    out = []
    for (dx, dy), speed in offsets:
        target = start.copy()
        target[:3, 3] += dx * ex + dy * ey
        res = kin.ik(FingerSpec.DISTAL, target, q)
        if not res.success:  # pragma: no cover - fixed geometry
            raise RuntimeError(f"trace IK failed for offset {(dx, dy)}: "
                               f"residual {res.residual:.3g}")
        q = res.q
        out.append((q, speed))
    return out


def record_snapback_trace(seed: int = 0, settle: float = 0.3) -> NDArray[np.float64]:
    """Run the motion; return one row per simulation step (columns :data:`COLUMNS`).

    Args:
        seed: seed of the sensor noise.
        settle: time [s] to hold still after each phase.

    Raises:
        RuntimeError: the run made a rigid collision (the trace would be invalid).

    """
    kin = FingerArmKinematics()
    with World([_box(kin)], WorldOptions(noise=NoiseModel.paper()), seed=seed) as world:
        box, skin = world.objects[0].name, world.objects[0].margin
        rows: list[list[float]] = []

        def record(command: JointPath | None) -> None:
            obs = world.step(command)
            true = world.true_state()[1]
            # (depths are into the true box: its collision surface is ``skin`` outside)
            touching = any(other == box and depth >= -CONTACT_DISTANCE - skin
                           for other, _, depth in world.sensing_contacts())
            rows.append([obs.t, *obs.finger_angles.tolist(), *true.tolist(), float(touching)])

        for q, speed in _waypoints(kin):
            record(JointPath(q, max_velocity=speed))
            while not world.path_done:
                record(None)
            end = world.time + settle
            while world.time < end:
                record(None)
        if world.rigid_collision_count:
            raise RuntimeError(f"rigid collisions while recording: {world.rigid_collisions}")
    return np.array(rows)


def write_trace(trace: NDArray[np.float64], path: Path, command: str = COMMAND) -> None:
    """Write ``trace`` as CSV: ``#`` comment lines (the command first), a header, the rows."""
    lines = [f"# produced by: {command}",
             f"# in_contact: pybullet contact of the distal link with the box within "
             f"{CONTACT_DISTANCE:g} m (ground truth, for tests only)",
             ",".join(COLUMNS)]
    for row in trace.tolist():
        lines.append(f"{row[0]:.6f}," + ",".join(f"{v:.9g}" for v in row[1:5])
                     + f",{int(row[5])}")
    Path(path).write_text("\n".join(lines) + "\n")


def load_trace(path: Path) -> dict[str, NDArray[np.float64]]:
    """Read a trace written by :func:`write_trace`: one array per column name."""
    with open(path) as f:
        lines = [line for line in f if not line.startswith("#")]
    names = lines[0].strip().split(",")
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    return {name: data[:, i] for i, name in enumerate(names)}


def _fit_accelerations(t: NDArray[np.float64], m: NDArray[np.float64],
                       window: int) -> NDArray[np.float64]:
    """Second derivative [rad/s^2] of a least-squares quadratic over the last ``window`` samples."""
    acc = np.full(len(m), np.nan)
    for i in range(window - 1, len(m)):
        ts = t[i - window + 1:i + 1] - t[i]
        acc[i] = 2.0 * np.polyfit(ts, m[i - window + 1:i + 1], 2)[0]
    return acc


def summarize(trace: NDArray[np.float64], threshold: float = math.radians(15.0),
              window: int = 5) -> dict[str, float]:
    """Statistics of a trace: snap-back samples and peak deflection accelerations.

    ``snapback_samples`` counts samples whose observed deflection exceeds
    ``threshold`` [rad] while the distal link touches nothing. Accelerations
    [rad/s^2] of the observed deflection magnitude are from a ``window``-sample
    quadratic fit (as a detector would estimate them) and from plain second
    differences, each at its peak over snap-back samples and over contact samples.
    """
    t = trace[:, 0]
    observed = np.array([deflection_angle(a) for a in trace[:, 1:3]])
    true = np.array([deflection_angle(a) for a in trace[:, 3:5]])
    contact = trace[:, 5] > 0.5
    snap = (observed > threshold) & ~contact
    fit = _fit_accelerations(t, observed, window)
    diff2 = np.full(len(t), np.nan)
    diff2[1:-1] = np.diff(observed, 2) / np.diff(t)[1:] ** 2
    in_contact = contact & (observed > threshold)

    def peak(values: NDArray[np.float64], mask: NDArray[np.bool_]) -> float:
        v = np.abs(values[mask])
        v = v[np.isfinite(v)]
        return float(v.max()) if len(v) else math.nan

    return {
        "samples": float(len(t)),
        "duration_s": float(t[-1] - t[0]),
        "max_observed_deflection_deg": math.degrees(float(observed.max())),
        "max_true_deflection_deg": math.degrees(float(true.max())),
        "contact_samples": float(contact.sum()),
        "snapback_samples": float(snap.sum()),
        "snapback_samples_true_above_threshold": float(((true > threshold) & ~contact).sum()),
        "peak_fit_acceleration_snapback": peak(fit, snap),
        "peak_fit_acceleration_contact": peak(fit, in_contact),
        "peak_diff2_acceleration_snapback": peak(diff2, snap),
        "peak_diff2_acceleration_contact": peak(diff2, in_contact),
    }


def main(argv: list[str] | None = None) -> int:
    """Entry point: ``python -m sim.record_trace OUT.csv [--seed N]``."""
    parser = argparse.ArgumentParser(prog="python -m sim.record_trace", description=__doc__)
    parser.add_argument("out", type=Path, help="CSV file to write")
    parser.add_argument("--seed", type=int, default=0, help="sensor noise seed")
    args = parser.parse_args(argv)
    trace = record_snapback_trace(seed=args.seed)
    command = f"python -m sim.record_trace {args.out}" + (
        f" --seed {args.seed}" if args.seed else "")
    write_trace(trace, args.out, command)
    for key, value in summarize(trace).items():
        print(f"{key}: {value:.6g}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
