"""A Rerun recording (``.rrd``) of an episode: the arm, the finger, its contacts, the map.

Everything is on the ``sim_time`` timeline (simulated seconds):

- ``world/target_volume`` (the box the agent was given) and ``world/table``, static;
- ``world/robot/<link>``: each link's frame, posed at ``rate`` [Hz] from the joint
  angles and deflections the agent measured, through the agent's own kinematics; under
  it, ``<link>/<n>``, the rigid bodies the planners check (spheres and cylinders,
  :meth:`robots.kinematics.FingerArmKinematics.rigid_bodies`) as static shapes, and
  ``world/robot/finger_distal``, the deflected distal link's box;
- ``plots/deflection_deg`` (three series: the deflection's magnitude and its two axes'
  angles, as measured) and ``plots/in_contact`` (the detector's flag), every tick;
- the map's voxels and the contact sets as they change (:mod:`explorer.io.rerun_map`);
- ``ground_truth/object``: the true object as a mesh, an entity of its own to switch off
  (ground truth, for the eye only: the agent never read it).

:class:`EpisodeRecorder` records a running episode (the loop calls it every tick; it logs
the map at ``rate`` and only what changed, and sends the motion it buffered every
:data:`SEND_EVERY` simulated seconds, so the file is in time order). :func:`replay`
writes the same recording after the fact from an episode folder that holds
``trajectory.npz`` (the map then appears once, as it ended).
A recording is written beside its path and moved there when complete, so a failed or
interrupted one leaves nothing.

``rerun-sdk`` is an optional dependency (``pip install 'space-sweeping-explorer[viz]'``);
:func:`require_rerun` says how to install it.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from explorer.exceptions import InvalidInputError
from explorer.io.rerun_map import MapLogger
from explorer.map.voxel_map import VoxelMap
from robots.finger import FingerSpec
from robots.kinematics import FingerArmKinematics
from robots.shapes import Box, Cylinder, Shape, Sphere

if TYPE_CHECKING:
    from explorer.runtime.episode import EpisodeRuntime
    from explorer.runtime.strategy import Tick

#: Default logging rate [Hz] of the poses and the map.
RATE_HZ = 10.0
#: Simulated time [s] between sends of the buffered motion (poses, deflection, flag), so
#: that the file stays in time order and a viewer streaming it sees the motion as it goes.
SEND_EVERY = 5.0
#: Application id of the recordings.
APPLICATION_ID = "space-sweeping-explorer"
#: The trajectory file an episode folder holds for :func:`replay`.
TRAJECTORY_FILE = "trajectory.npz"
#: The recording's name in an episode folder (``explorer run --record``, :func:`replay`).
RECORDING_FILE = "episode.rrd"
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
    if p.is_dir():
        raise InvalidInputError(f"{p} is a folder, not a .rrd file")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InvalidInputError(f"the folder of {p} does not exist")
    if not os.access(parent, os.W_OK):
        raise InvalidInputError(f"cannot write into {parent}")
    return p


# ---------------------------------------------------------------------- the streams
def _open(path: Path, recording_id: str, target_lo: NDArray[np.float64],
          target_hi: NDArray[np.float64]) -> tuple[Any, Path]:
    import rerun as rr

    partial = path.with_name(f".{path.name}.partial")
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


def _close(rec: Any, partial: Path, path: Path) -> Path:
    rec.flush()
    rec.disconnect()  # closes the file sink: its footer is written
    os.replace(partial, path)
    return path


def _discard(rec: Any, partial: Path) -> None:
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


# ---------------------------------------------------------------------- a live episode
class EpisodeRecorder:
    """Records a running episode; give it to ``drive`` as its ``observer``.

    Args:
        path: the ``.rrd`` file to write (see :func:`check_record_path`).
        rt: the episode's runtime (its kinematics, map, sweeper and target volume).
        rate: logging rate [Hz] of the map and the poses (simulated time).
        recording_id: Rerun's id for the recording (default: the file's stem).
    """

    def __init__(self, path: str | os.PathLike[str], rt: EpisodeRuntime, rate: float = RATE_HZ,
                 recording_id: str | None = None) -> None:
        require_rerun()
        if not (np.isfinite(rate) and rate > 0):
            raise InvalidInputError(f"rate must be a positive frequency [Hz], got {rate!r}")
        self.path = check_record_path(path)
        self.rate = float(rate)
        self.kin, self.map, self.sweeper = rt.kinematics, rt.map, rt.sweeper
        t0 = time.perf_counter()
        self.rec, self._partial = _open(self.path, recording_id or self.path.stem,
                                        rt.target_lo, rt.target_hi)
        self.maps = MapLogger(self.rec, self.map.grid)
        log_static(self.rec, self.kin, rt.target_lo, rt.target_hi)
        grid = self.map.grid
        pad = rt.margin + rt.tip_margin + 3 * grid.resolution
        self._links = {}  # link -> centre and half sizes [m] of its box, padded, in its frame
        for name, shape in rt.world.spec.shapes.items():
            lo, hi = shape.local_bounds()
            self._links[name] = (0.5 * (lo + hi), 0.5 * (hi - lo) + pad)
        self._next = 0.0
        self._t = 0.0
        # the ticks since the motion was last sent: t, q_arm, finger_angles, in_contact
        self._rows: list[tuple[float, ...]] = []
        self._send_at = SEND_EVERY
        #: wall time [s] the recording cost: opening it (``open_s``: importing Rerun, the
        #: static entities), in the loop (``loop_s``), at the end (``finish_s``: the motion,
        #: the last frame); ``frames`` logged; ``final_fixes``: chunks the last frame's
        #: full comparison found changed that the dirty boxes had missed (should be 0)
        self.stats: dict[str, float] = {"open_s": time.perf_counter() - t0, "loop_s": 0.0,
                                        "finish_s": 0.0, "frames": 0, "final_fixes": 0}

    def __call__(self, tick: Tick, rt: EpisodeRuntime) -> None:  # noqa: D102
        t0 = time.perf_counter()
        u = tick.update
        if u.emptied or u.opened is not None or u.localized or u.falsified:
            self._mark_links(tick)
            for sid in (*((u.opened,) if u.opened is not None else ()), *u.localized,
                        *u.falsified):
                s = self.sweeper.sets[sid]
                self.maps.mark(s.lo, s.hi)
        obs = tick.obs
        self._t = float(obs.t)
        if self._t >= self._send_at:  # SEND_EVERY s buffered: send them, in time order
            self._send_motion(last=False)
            self._send_at = (np.floor(self._t / SEND_EVERY) + 1.0) * SEND_EVERY
        self._rows.append((self._t, *obs.q_arm, *obs.finger_angles, float(tick.in_contact)))
        if self._t >= self._next:
            self._frame()
            self._next = (np.floor(self._t * self.rate) + 1.0) / self.rate
        self.stats["loop_s"] += time.perf_counter() - t0

    def _send_motion(self, last: bool) -> None:
        """Send the ticks buffered since the last send (poses, deflection, contact flag)."""
        if not self._rows:
            return
        a = np.asarray(self._rows)
        self._rows = []
        log_motion(self.rec, self.kin, {"t": a[:, 0], "q_arm": a[:, 1:8],
                                        "finger_angles": a[:, 8:10], "in_contact": a[:, 10]},
                   self.rate, last)

    def _mark_links(self, tick: Tick) -> None:
        """Mark the voxels around the finger's links now (where this tick changed the map)."""
        poses = self.kin.link_poses(tick.obs.q_arm, tick.obs.finger_angles)
        grid = self.map.grid
        for name, (c, h) in self._links.items():
            T = poses[name]
            R = T[:3, :3]
            centre, half = R @ c + T[:3, 3], np.abs(R) @ h
            lo = np.floor((centre - half - grid.origin_array) / grid.resolution).astype(np.int64)
            hi = np.ceil((centre + half - grid.origin_array) / grid.resolution).astype(np.int64)
            self.maps.mark(lo, hi + 1)

    def _frame(self) -> None:
        self.rec.set_time("sim_time", duration=self._t)
        self.maps.log_dirty(self.map)
        self.maps.log_sets(self.sweeper.sets)
        self.stats["frames"] += 1

    def finish(self, truth: tuple[NDArray[np.float64], NDArray[np.int64]] | None = None
               ) -> Path:
        """Log the last frame, the motion not yet sent, and ``truth`` (vertices, faces); write."""
        t0 = time.perf_counter()
        try:
            self.rec.set_time("sim_time", duration=self._t)
            # the whole explored map compared once: anything the dirty boxes missed is
            # logged now and counted (a test holds this at 0)
            self.stats["final_fixes"] = self.maps.log_all(self.map)
            self.maps.log_sets(self.sweeper.sets)
            self._send_motion(last=True)
            if truth is not None:
                log_truth(self.rec, *truth)
            path = _close(self.rec, self._partial, self.path)
        except BaseException:
            self.abort()
            raise
        self.stats["finish_s"] += time.perf_counter() - t0
        return path

    def abort(self) -> None:
        """Drop the recording (nothing is left at ``path``)."""
        _discard(self.rec, self._partial)


# ---------------------------------------------------------------------- after the fact
def save_trajectory(path: str | os.PathLike[str], trace: Mapping[str, NDArray[np.float64]]
                    ) -> Path:
    """Write ``trajectory.npz`` (schema ``trajectory/1``) atomically; returns the path.

    Per tick: ``t`` [s], ``q_arm`` [rad], ``finger_angles`` [rad] and ``in_contact``
    (0/1), as the agent measured them.
    """
    from explorer.io.safe_write import atomic_write

    p = Path(path)
    arrays: dict[str, Any] = {k: np.asarray(trace[k], dtype=np.float64)
                              for k in ("t", "q_arm", "finger_angles", "in_contact")}
    arrays["schema"] = np.array("trajectory/1")

    def write(f: Any) -> None:
        np.savez_compressed(f, **arrays)

    atomic_write(p, write)
    return p


def load_trajectory(path: str | os.PathLike[str]) -> dict[str, NDArray[np.float64]]:
    """Read ``trajectory.npz`` back (InvalidInputError, one line, if it is not one)."""
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as z:
            if str(z["schema"]) != "trajectory/1":
                raise InvalidInputError(f"{p} is not a trajectory/1 file")
            out = {k: np.asarray(z[k], dtype=np.float64)
                   for k in ("t", "q_arm", "finger_angles", "in_contact")}
    except (OSError, KeyError, ValueError) as e:
        if isinstance(e, InvalidInputError):
            raise
        raise InvalidInputError(f"cannot read {p} as a trajectory: {e}") from e
    n = len(out["t"])
    shapes = {"q_arm": (n, 7), "finger_angles": (n, 2), "in_contact": (n,)}
    if any(out[k].shape != s for k, s in shapes.items()):
        raise InvalidInputError(f"{p}: its arrays do not have one row per tick")
    return out


def replay(folder: str | os.PathLike[str], out: str | os.PathLike[str] | None = None) -> Path:
    """Write the recording of an episode folder to ``out`` (default ``FOLDER/episode.rrd``).

    From its ``episode.json``, ``map.npz``, ``trajectory.npz`` and ``object.obj`` (if
    there is one); the map and the sets appear at the last tick, as they ended.

    Raises:
        InvalidInputError: a file is missing or unreadable, or rerun-sdk is not installed.
    """
    from explorer.io.map_io import load_map

    require_rerun()
    d = Path(folder)
    for name in ("episode.json", "map.npz", TRAJECTORY_FILE):
        if not (d / name).is_file():
            hint = " (explorer run writes it)" if name == TRAJECTORY_FILE else ""
            raise InvalidInputError(f"{d} has no {name}{hint}")
    path = check_record_path(d / RECORDING_FILE if out is None else out)
    try:
        doc = json.loads((d / "episode.json").read_text())
        lo, hi = (np.asarray(doc["target_volume"][k], float) for k in ("lo", "hi"))
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise InvalidInputError(f"cannot read {d / 'episode.json'}: {e}") from e
    vmap, arrays = load_map(d / "map.npz")
    trace = load_trajectory(d / TRAJECTORY_FILE)
    kin = FingerArmKinematics()
    rec, partial = _open(path, d.name or "episode", lo, hi)
    try:
        log_static(rec, kin, lo, hi)
        rec.set_time("sim_time", duration=float(trace["t"][-1]) if len(trace["t"]) else 0.0)
        MapLogger(rec, vmap.grid).log_all(vmap)
        _log_saved_sets(rec, vmap, arrays)
        log_motion(rec, kin, trace)
        mesh = doc.get("object_mesh")
        if mesh and (d / mesh).is_file():
            import trimesh

            m: Any = trimesh.load(d / mesh, force="mesh", process=False)
            log_truth(rec, np.asarray(m.vertices), np.asarray(m.faces))
        return _close(rec, partial, path)
    except BaseException:
        _discard(rec, partial)
        raise


def _log_saved_sets(rec: Any, vmap: VoxelMap, a: Mapping[str, NDArray[Any]]) -> None:
    """The contact sets of a ``map.npz`` (its ``set_*`` arrays), coloured by status."""
    import rerun as rr

    from explorer.io.map_io import STATUS_CODES
    from explorer.io.rerun_map import SET_COLORS

    if "set_offsets" not in a:
        return
    by_code = {code: status for status, code in STATUS_CODES.items()}
    g = vmap.grid
    shift = np.round((a["target_origin"] - g.origin_array) / g.resolution).astype(np.int64)
    off, keys, status = a["set_offsets"], a["set_voxels"], a["set_status"]
    for i in range(len(status)):
        ijk = np.stack(np.unravel_index(keys[off[i]:off[i + 1]], tuple(a["target_shape"])),
                       axis=1) + shift
        rec.log(f"world/sets/{i}", rr.Points3D(g.centers(ijk), radii=0.25 * g.resolution,
                                               colors=SET_COLORS[by_code[int(status[i])]]))
