"""Planning and ranking: grasp candidates on a map, best first.

The paper's application V-E: the map holds localized contacts with normals and
the free space around them, which is what a grasp planner needs. :func:`plan`
takes the map's surface points (:mod:`~explorer.grasping.surface`), the hand
poses on their antipodal pairs (:mod:`~explorer.grasping.candidates`), keeps the
poses whose hand, approach and closing sweep lie in known-free space
(:mod:`~explorer.grasping.regions`), and ranks them.

**Score** in [0, 1]: ``0.6 * antipodality + 0.25 * top-down-ness + 0.15 *
centring``, where antipodality is how far inside the friction cone both normals
are, top-down-ness is ``max(0, -z_hand . z_world)``, and centring is one less
the contacts' offset across the pads relative to the pad's half width.
Candidates within 8 mm and 15 deg of a better one are dropped (:func:`dedupe`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from explorer.grasping.candidates import UP, GraspCandidate, HandPose, hand_poses, quaternion_xyzw
from explorer.grasping.options import GraspOptions
from explorer.grasping.regions import RegionChecker, hand_regions
from explorer.grasping.surface import SurfacePoint, localized_surface, read_map, vec3
from explorer.io.free_space import FreeSpace
from explorer.map.voxel_map import VoxelMap
from robots.hand import panda_hand_geometry


@dataclass(frozen=True)
class GraspPlan:
    """Candidates and what happened to the rest.

    Attributes:
        candidates: the kept grasps, best first.
        surface: the surface points used.
        skipped_table: localized sets skipped because they lie on the table.
        pairs: antipodal pairs that fit the hand with both contacts on the pads.
        rejected: candidates rejected, by the check that failed.
        message: one plain sentence on the outcome.
    """

    candidates: tuple[GraspCandidate, ...]
    surface: tuple[SurfacePoint, ...]
    skipped_table: int
    pairs: int
    rejected: Mapping[str, int] = field(default_factory=dict)
    message: str = ""


def _candidate(pose: HandPose, surface: Sequence[SurfacePoint], checked: int,
               opt: GraspOptions) -> GraspCandidate:
    """A hand pose that passed every check, scored, with the reason it was kept."""
    R, tcp = pose.rotation, pose.tcp
    z = R[:, 2]
    top = max(0.0, float(-z @ UP))
    score = 0.6 * pose.antipodality + 0.25 * top + 0.15 * pose.centring
    si, sj = surface[pose.contacts[0]], surface[pose.contacts[1]]
    angle = np.degrees(np.arccos(np.clip(-np.dot(si.normal, sj.normal), -1, 1)))
    tilt = np.degrees(np.arccos(np.clip(-z @ UP, -1, 1)))
    reason = (
        f"antipodal sets {si.set_id} & {sj.set_id} "
        f"({pose.separation * 1e3:.1f} mm apart, normals {180 - angle:.0f} deg from "
        f"opposite, within {np.degrees(np.arccos(pose.line_cos)):.0f} deg of the grasp "
        f"line); approach {tilt:.0f} deg from vertical: palm, fingers, "
        f"{opt.approach_distance * 1e3:.0f} mm approach and closing sweep "
        f"in Empty voxels ({checked} checked)"
        + ("; beyond the target volume: vision prior" if opt.free_outside_target else "")
    )
    return GraspCandidate(
        vec3(tcp), quaternion_xyzw(R), float(pose.width), float(score), reason,
        (si.set_id, sj.set_id), pose.separation, vec3(z), vec3(R[:, 1]), checked,
    )


def plan(
    source: str | Path | VoxelMap,
    options: GraspOptions | None = None,
    arrays: Mapping[str, NDArray] | None = None,
) -> GraspPlan:
    """Plan grasps on a map (path to ``map.npz``, or a map with its ``set_*`` ``arrays``).

    Raises:
        MapFormatError: not a ``voxel-map/1`` ``.npz`` (another schema, an
            unknown format, unreadable, inconsistent contact sets).
    """
    opt = options or GraspOptions()
    vmap, arr = read_map(source, arrays)
    geometry = panda_hand_geometry()
    surface, on_table = localized_surface(vmap, arr, opt)
    if not surface:
        msg = "no grasps: the map has no localized surface" + (
            f" off the table ({on_table} localized sets lie on the table)" if on_table else ""
        )
        return GraspPlan((), (), on_table, 0, {}, msg)
    checker = RegionChecker(FreeSpace.from_map(vmap), opt)
    rejected: dict[str, int] = {}
    found: list[GraspCandidate] = []
    pairs = 0
    last_pair = None
    for pose in hand_poses(surface, opt, geometry, rejected):
        if pose.contacts != last_pair:
            pairs += 1
            last_pair = pose.contacts
            regions = hand_regions(pose.width, pose.separation + 2 * opt.stop_margin, opt,
                                   geometry)
        why, n = "", 0
        for name, c, h in regions:
            why, k = checker.check(pose.rotation, pose.tcp, c, h)
            n += k
            if why:
                why = f"{name.split(':')[0]} {why}"
                break
        if why:
            rejected[why] = rejected.get(why, 0) + 1
            continue
        found.append(_candidate(pose, surface, n, opt))
    kept = dedupe(sorted(found, key=lambda c: -c.score), opt)[: opt.max_candidates]
    if kept:
        msg = f"{len(kept)} grasps from {pairs} antipodal pairs of {len(surface)} surface points"
    elif pairs:
        msg = (f"no grasps: {pairs} antipodal pairs, but no hand pose passed the free-space "
               f"checks ({', '.join(f'{k}: {v}' for k, v in sorted(rejected.items()))})")
    elif rejected.get("too wide"):
        msg = (f"no grasps: the {rejected['too wide']} antipodal pairs among {len(surface)} "
               f"surface points are all wider than the hand's "
               f"{geometry.max_opening * 1e3:.0f} mm opening less twice the jaw clearance")
    else:
        msg = f"no grasps: no antipodal pair among {len(surface)} surface points"
    return GraspPlan(tuple(kept), tuple(surface), on_table, pairs, rejected, msg)


def dedupe(cands: Sequence[GraspCandidate], options: GraspOptions) -> list[GraspCandidate]:
    """``cands`` (best first) less each one near a better one kept before it.

    Near: within ``options.dedupe_distance`` [m], approach axes within
    ``options.dedupe_angle`` [rad], closing axes within it up to sign.
    """
    cos_a = np.cos(options.dedupe_angle)
    kept: list[GraspCandidate] = []
    for c in cands:
        p, z, y = np.asarray(c.position), np.asarray(c.approach), np.asarray(c.closing)
        if any(
            np.linalg.norm(p - np.asarray(k.position)) < options.dedupe_distance
            and z @ np.asarray(k.approach) > cos_a
            and abs(y @ np.asarray(k.closing)) > cos_a
            for k in kept
        ):
            continue
        kept.append(c)
    return kept


def plan_grasps(
    source: str | Path | VoxelMap,
    options: GraspOptions | None = None,
    arrays: Mapping[str, NDArray] | None = None,
) -> list[GraspCandidate]:
    """Grasp candidates on a map, best first (see :func:`plan` for the details)."""
    return list(plan(source, options, arrays).candidates)
