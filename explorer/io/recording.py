"""A Rerun recording (``.rrd``) of a running episode: the arm, the finger, its contacts, the map.

:class:`EpisodeRecorder` is the loop's observer (``drive(..., observer=)``): every tick it
buffers the measured joint angles, deflections and contact flag and marks where the map
may have changed; at ``rate`` [Hz] it logs the map's chunks and the contact sets that
changed (:mod:`explorer.io.rerun_map`); every :data:`SEND_EVERY` simulated seconds it sends
the buffered motion (:func:`explorer.io.rerun_log.log_motion`), so the file is in time
order. The entities are :mod:`explorer.io.rerun_log`'s. :func:`explorer.io.trajectory.replay`
writes the same recording after the fact from an episode folder.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from explorer.exceptions import InvalidInputError
from explorer.io.rerun_log import (
    RATE_HZ,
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
from explorer.map.link_voxels import LinkVoxelizer
from explorer.map.voxel_map import candidate_box

if TYPE_CHECKING:
    from explorer.runtime.episode import EpisodeRuntime
    from explorer.runtime.strategy import Tick

#: Simulated time [s] between sends of the buffered motion (poses, deflection, flag), so
#: that the file stays in time order and a viewer streaming it sees the motion as it goes.
SEND_EVERY = 5.0
#: The recording's name in an episode folder (``explorer run --record`` without a path).
RECORDING_FILE = "episode.rrd"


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
        self.rec, self._partial = open_stream(self.path, recording_id or self.path.stem,
                                        rt.target_lo, rt.target_hi)
        self.maps = MapLogger(self.rec, self.map.grid)
        log_static(self.rec, self.kin, rt.target_lo, rt.target_hi)
        res = self.map.grid.resolution
        # how far past a link's bounds this tick's sweep can have changed a voxel
        self._pad = rt.margin + rt.tip_margin + 2 * res
        self._links = {name: LinkVoxelizer(shape, res, 0.0)
                       for name, shape in rt.world.spec.shapes.items()}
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
        for name, link in self._links.items():
            self.maps.mark(*candidate_box(self.map.grid, link, poses[name], self._pad))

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
            path = close_stream(self.rec, self._partial, self.path)
        except BaseException:
            self.abort()
            raise
        self.stats["finish_s"] += time.perf_counter() - t0
        return path

    def abort(self) -> None:
        """Drop the recording (nothing is left at ``path``)."""
        discard_stream(self.rec, self._partial)
