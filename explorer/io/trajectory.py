"""``trajectory.npz`` (what the agent measured, tick by tick) and recordings made from it.

:func:`save_trajectory` and :func:`load_trajectory` write and read the file ``explorer run``
leaves in its folder; :func:`replay` turns an episode folder into a Rerun recording (the
entities of :mod:`explorer.io.rerun_log`; the map and the sets appear once, as they ended).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from explorer.exceptions import InvalidInputError
from explorer.io.rerun_log import (
    check_record_path,
    close_stream,
    discard_stream,
    log_motion,
    log_static,
    log_truth,
    open_stream,
    require_rerun,
)
from explorer.io.rerun_map import MapLogger
from robots.kinematics import FingerArmKinematics

#: The trajectory file an episode folder holds for :func:`replay`.
TRAJECTORY_FILE = "trajectory.npz"
#: :func:`replay`'s recording in an episode folder (not ``explorer run --record``'s
#: ``episode.rrd``, so that a replay never replaces a live recording).
REPLAY_FILE = "replay.rrd"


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
    """Write the recording of an episode folder to ``out`` (default ``FOLDER/replay.rrd``).

    From its ``episode.json``, ``map.npz``, ``trajectory.npz`` and ``object.obj`` (if
    there is one); the map and the sets appear at the last tick, as they ended.

    Raises:
        InvalidInputError: a file is missing or unreadable, or rerun-sdk is not installed.
    """
    from explorer.io.map_io import load_map, sets_from_arrays

    require_rerun()
    d = Path(folder)
    for name in ("episode.json", "map.npz", TRAJECTORY_FILE):
        if not (d / name).is_file():
            hint = " (explorer run writes it)" if name == TRAJECTORY_FILE else ""
            raise InvalidInputError(f"{d} has no {name}{hint}")
    path = check_record_path(d / REPLAY_FILE if out is None else out)
    try:
        doc = json.loads((d / "episode.json").read_text())
        lo, hi = (np.asarray(doc["target_volume"][k], float) for k in ("lo", "hi"))
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise InvalidInputError(f"cannot read {d / 'episode.json'}: {e}") from e
    vmap, arrays = load_map(d / "map.npz")
    trace = load_trajectory(d / TRAJECTORY_FILE)
    kin = FingerArmKinematics()
    rec, partial = open_stream(path, d.name or "episode", lo, hi)
    try:
        log_static(rec, kin, lo, hi)
        rec.set_time("sim_time", duration=float(trace["t"][-1]) if len(trace["t"]) else 0.0)
        maps = MapLogger(rec, vmap.grid)
        maps.log_all(vmap)
        maps.log_sets(sets_from_arrays(arrays))
        log_motion(rec, kin, trace)
        mesh = doc.get("object_mesh")
        if mesh and (d / mesh).is_file():
            import trimesh

            m: Any = trimesh.load(d / mesh, force="mesh", process=False)
            log_truth(rec, np.asarray(m.vertices), np.asarray(m.faces))
        return close_stream(rec, partial, path)
    except BaseException:
        discard_stream(rec, partial)
        raise
