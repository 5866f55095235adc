"""The Rerun side of a recording: the stream, its layout, the robot, the motion, the truth.

Entities, all on the ``sim_time`` timeline (simulated seconds):

- ``world/target_volume`` (the box the agent was given) and ``world/table``, static;
- ``world/robot/<link>``: each link's frame, posed at a rate [Hz] from the joint angles and
  deflections the agent measured, through the agent's own kinematics; under it,
  ``<link>/<n>``, the rigid bodies the planners check (spheres and cylinders,
  :meth:`robots.kinematics.FingerArmKinematics.rigid_bodies`) as static shapes, and
  ``world/robot/finger_distal``, the deflected distal link's box (:func:`log_static`,
  :func:`log_motion`);
- ``plots/deflection_deg`` (three series: the deflection's magnitude and its two axes'
  angles, as measured) and ``plots/in_contact`` (the detector's flag), every tick;
- ``ground_truth/object``: the true object as a mesh, an entity of its own to switch off
  (ground truth, for the eye only: the agent never read it; :func:`log_truth`).

The map and the contact sets are :mod:`explorer.io.rerun_map`'s. A stream writes beside its
path (:func:`open_stream`) and is moved there when complete (:func:`close_stream`), or
dropped (:func:`discard_stream`), so a failed or interrupted recording leaves nothing.

``rerun-sdk`` is an optional dependency (``pip install 'space-sweeping-explorer[viz]'``);
:func:`require_rerun` says how to install it.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from explorer.exceptions import InvalidInputError
from explorer.io.safe_write import check_destination, temp_name
from robots.finger import FingerSpec
from robots.kinematics import FingerArmKinematics
from robots.shapes import Box, Cylinder, Shape, Sphere

#: Default logging rate [Hz] of the poses and the map.
RATE_HZ = 10.0
#: Application id of the recordings.
APPLICATION_ID = "space-sweeping-explorer"
INSTALL_HINT = "pip install 'space-sweeping-explorer[viz]' (the rerun-sdk package)"


def require_rerun() -> None:
    """Raise :class:`InvalidInputError` (with how to install it) unless rerun-sdk imports."""
    if importlib.util.find_spec("rerun") is None:
        raise InvalidInputError(
            f"recording needs rerun-sdk, which is not installed: {INSTALL_HINT}")


def check_record_path(path: str | os.PathLike[str]) -> Path:
    """The ``.rrd`` path a recording may be written to, checked (InvalidInputError if not)."""
    p = Path(path)
    if p.suffix != ".rrd":
        raise InvalidInputError(f"a recording is a .rrd file, got {str(p)!r}")
    check_destination(p)  # absent or a regular file: not a folder, symlink or device
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InvalidInputError(f"the folder of {p} does not exist")
    if not os.access(parent, os.W_OK):
        raise InvalidInputError(f"cannot write into {parent}")
    return p


def open_stream(path: Path, recording_id: str, target_lo: NDArray[np.float64],
                target_hi: NDArray[np.float64]) -> tuple[Any, Path]:
    """A recording stream writing to a partial file beside ``path``: (stream, partial path).

    It opens with the layout of :func:`_blueprint`, z up, and the deflection's series named.
    """
    import rerun as rr

    partial = temp_name(path.parent, path.name)  # a killed run's is removed by the next
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
    rec.save(str(partial), default_blueprint=_blueprint(target_lo, target_hi))
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log("plots/deflection_deg", rr.SeriesLines(
        names=["magnitude", "x axis", "y axis"],
        colors=np.array([0x202020FF, 0xD03030FF, 0x3060D0FF], dtype=np.uint32)),
        static=True)
    return rec, partial


def _blueprint(lo: NDArray[np.float64], hi: NDArray[np.float64]) -> Any:
    """The layout a recording opens with.

    The 3D scene framed on the target volume, the deflection and the contact flag beside it.
    """
    import rerun.blueprint as rrb

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    centre, size = 0.5 * (lo + hi), float(np.linalg.norm(hi - lo))
    eye = centre + size * np.array([-0.9, -1.3, 0.9])  # from the front left, above
    return rrb.Blueprint(rrb.Horizontal(
        rrb.Spatial3DView(name="episode", origin="/", eye_controls=rrb.EyeControls3D(
            position=eye.tolist(), look_target=centre.tolist(), eye_up=[0.0, 0.0, 1.0])),
        rrb.Vertical(
            rrb.TimeSeriesView(name="deflection [deg]", origin="/plots/deflection_deg"),
            rrb.TimeSeriesView(name="in contact", origin="/plots/in_contact"),
            rrb.TextDocumentView(name="ground truth", origin="/ground_truth"),
            row_shares=[3, 2, 1]),
        column_shares=[3, 1]), collapse_panels=True)


def close_stream(rec: Any, partial: Path, path: Path) -> Path:
    """Finish the stream (its file's footer written) and move the file to ``path``."""
    rec.flush()
    rec.disconnect()  # closes the file sink: its footer is written
    os.replace(partial, path)
    return path


def discard_stream(rec: Any, partial: Path) -> None:
    """Drop the stream and its partial file."""
    with contextlib.suppress(Exception):
        rec.disconnect()
    partial.unlink(missing_ok=True)


def _shape_archetype(shape: Shape) -> Any:
    import rerun as rr

    grey = (170, 170, 180, 255)
    if isinstance(shape, Box):
        return rr.Boxes3D(half_sizes=[0.5 * np.asarray(shape.size)], colors=grey,
                          fill_mode="solid")
    if isinstance(shape, Sphere):
        return rr.Ellipsoids3D(half_sizes=[[shape.radius] * 3], colors=grey, fill_mode="solid")
    if isinstance(shape, Cylinder):
        return rr.Cylinders3D(lengths=[shape.height], radii=[shape.radius], colors=grey,
                              fill_mode="solid")
    lo, hi = shape.local_bounds()  # any other shape: its box
    return rr.Boxes3D(centers=[0.5 * (lo + hi)], half_sizes=[0.5 * (hi - lo)], colors=grey)


def _links(kin: FingerArmKinematics) -> list[str]:
    """The links whose frames carry the rigid bodies, in chain order."""
    return list(dict.fromkeys(b.link for b in kin.rigid_bodies()))


def log_static(rec: Any, kin: FingerArmKinematics, target_lo: NDArray[np.float64],
               target_hi: NDArray[np.float64]) -> None:
    """The target volume, the table top, and the robot's shapes (posed by :func:`log_motion`).

    Each rigid body is a child of its link's entity, ``world/robot/<link>/<n>``, at its
    fixed pose in the link's frame; the distal link is ``world/robot/finger_distal``.
    """
    import rerun as rr

    lo, hi = np.asarray(target_lo, float), np.asarray(target_hi, float)
    rec.log("world/target_volume", rr.Boxes3D(centers=[0.5 * (lo + hi)],
                                              half_sizes=[0.5 * (hi - lo)],
                                              colors=0x78DC78FF), static=True)
    rec.log("world/table", rr.Boxes3D(centers=[[0.5, 0.0, -0.0005]],
                                      half_sizes=[[0.5, 0.5, 0.0005]],
                                      colors=0xC8BEAA50, fill_mode="solid"), static=True)
    for i, b in enumerate(kin.rigid_bodies()):
        name = f"world/robot/{b.link}/{i:02d}"
        rec.log(name, rr.Transform3D(translation=b.pose[:3, 3], mat3x3=b.pose[:3, :3]),
                static=True)
        rec.log(name, _shape_archetype(b.shape), static=True)
    rec.log(f"world/robot/{FingerSpec.DISTAL}", _shape_archetype(kin.spec.distal), static=True)


def quaternions_xyzw(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit quaternions (n, 4), ``x y z w``, of rotation matrices ``R`` (n, 3, 3).

    Shepperd's method, vectorised: each row takes the branch of its largest of ``w``,
    ``x``, ``y``, ``z`` (no division by a small number).
    """
    R = np.asarray(R, dtype=np.float64).reshape(-1, 3, 3)
    m00, m11, m22 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    tr = m00 + m11 + m22
    q = np.empty((len(R), 4))
    cases = np.argmax(np.stack([tr, m00, m11, m22], axis=1), axis=1)
    for case in range(4):
        k = cases == case
        if not k.any():
            continue
        r = R[k]
        if case == 0:
            s = 2.0 * np.sqrt(1.0 + tr[k])
            q[k] = np.stack([(r[:, 2, 1] - r[:, 1, 2]) / s, (r[:, 0, 2] - r[:, 2, 0]) / s,
                             (r[:, 1, 0] - r[:, 0, 1]) / s, 0.25 * s], axis=1)
        else:
            i = case - 1
            j, n = (i + 1) % 3, (i + 2) % 3
            s = 2.0 * np.sqrt(1.0 + r[:, i, i] - r[:, j, j] - r[:, n, n])
            v = np.empty((int(k.sum()), 4))
            v[:, i] = 0.25 * s
            v[:, j] = (r[:, j, i] + r[:, i, j]) / s
            v[:, n] = (r[:, n, i] + r[:, i, n]) / s
            v[:, 3] = (r[:, n, j] - r[:, j, n]) / s
            q[k] = v
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def log_motion(rec: Any, kin: FingerArmKinematics, trace: Mapping[str, NDArray[np.float64]],
               rate: float = RATE_HZ, last: bool = True) -> None:
    """Poses (at ``rate`` [Hz]) and the deflection and contact flag (every tick) of a trace.

    ``trace`` holds ``t`` (n,) [s], ``q_arm`` (n, 7) [rad], ``finger_angles`` (n, 2)
    [rad] and ``in_contact`` (n,), as :func:`explorer.runtime.episode.drive` records it.
    A pose is logged at the first tick of every ``1 / rate`` s, and with ``last`` at the
    trace's last tick too.
    """
    import rerun as rr

    t = np.asarray(trace["t"], dtype=np.float64)
    if not len(t):
        return
    fa = np.asarray(trace["finger_angles"], dtype=np.float64)
    deg = np.degrees(fa)
    time_col = [rr.TimeColumn("sim_time", duration=t)]
    series = np.column_stack([np.linalg.norm(deg, axis=1), deg])
    rec.send_columns("plots/deflection_deg", indexes=time_col,
                     columns=rr.Scalars.columns(scalars=series))
    rec.send_columns("plots/in_contact", indexes=time_col, columns=rr.Scalars.columns(
        scalars=np.asarray(trace["in_contact"], dtype=np.float64)))
    keep = np.flatnonzero(np.diff(np.floor(t * rate + 1e-9), prepend=-1.0) > 0)
    if last and (not len(keep) or keep[-1] != len(t) - 1):
        keep = np.append(keep, len(t) - 1)
    if not len(keep):
        return
    q = np.asarray(trace["q_arm"], dtype=np.float64)[keep]
    links = [*_links(kin), FingerSpec.DISTAL]
    poses = np.empty((len(links), len(keep), 4, 4))
    for row, i in enumerate(keep):
        frames = kin.frame_poses(q[row])
        for li, link in enumerate(links[:-1]):
            poses[li, row] = frames[link]
        poses[-1, row] = kin.link_poses(q[row], fa[i])[FingerSpec.DISTAL]
    times = [rr.TimeColumn("sim_time", duration=t[keep])]
    for li, link in enumerate(links):
        rec.send_columns(f"world/robot/{link}", indexes=times, columns=rr.Transform3D.columns(
            translation=poses[li, :, :3, 3], quaternion=quaternions_xyzw(poses[li, :, :3, :3])))


def log_truth(rec: Any, vertices: NDArray[np.float64], faces: NDArray[np.int64]) -> None:
    """The true object (world frame [m]) under ``ground_truth/``, marked as such."""
    import rerun as rr

    rec.log("ground_truth", rr.TextDocument(
        "Ground truth: the true object as placed, for the eye only. The agent never read it; "
        "switch this entity off to see what the finger found."), static=True)
    rec.log("ground_truth/object", rr.Mesh3D(
        vertex_positions=np.asarray(vertices, np.float32),
        triangle_indices=np.asarray(faces, np.uint32), albedo_factor=(200, 200, 210, 90)),
        static=True)
