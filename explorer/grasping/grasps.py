"""Parallel-jaw (Panda hand) grasps from a map's localized surface and its free space.

The paper's application V-E: the map holds localized contacts with normals and
the free space around them, which is what a grasp planner needs. Candidates:

1. **Surface points**: the localized contact sets (``set_status`` 1) with a
   finite normal: centroid of their voxels and their outward normal. Sets at the
   table (centroid within ``table_clearance`` of the table top, or normal within
   30 deg of up near it) are not the object and are skipped.
2. **Antipodal pairs**: two surface points ``a``, ``b`` whose normals point away
   from each other along the line ``u = (b - a) / |b - a|`` (each within
   ``friction_angle`` of it) and whose distance plus twice ``jaw_clearance`` fits
   the hand's 80 mm opening. The grasp centre (the TCP) is their midpoint,
   shifted by ``depth_offsets`` along the approach; the closing direction (hand
   y) is ``u``; the approach (hand z) is perpendicular to it, turned from
   straight down towards the horizontal by each of ``approach_angles``.
3. **Free-space checks** (:class:`explorer.io.free_space.FreeSpace`), each on every
   voxel that may overlap the region (voxel centres within the region grown by
   half a voxel diagonal): the palm and fingers at the open width swept along the
   approach from ``approach_distance`` back, and each finger's closing sweep from
   the open width to ``stop_margin`` short of the contacts. Inside the target
   volume every such voxel must be Empty. Outside it the map knows nothing; the
   target volume is by construction the region that holds the object (the
   vision system's box), so space outside it above the table is free under
   that prior (``free_outside_target``); parts must then clear the table top by
   ``table_clearance``. With ``free_outside_target=False`` the whole hand must
   lie in Empty voxels.
4. **Score** in [0, 1]: ``0.6 * antipodality + 0.25 * top-down-ness + 0.15 *
   centring``, where antipodality is how far inside the friction cone both
   normals are, top-down-ness is ``max(0, -z_hand . z_world)``, and centring is
   one less the contacts' offset across the pads relative to the pad's half
   width. Candidates within 8 mm and 15 deg of a better one are dropped.

Grasp poses follow the Panda hand convention (``sim.hand``): ``position`` is the
TCP (centre between the finger pads, 103.4 mm along z from the hand frame),
``quaternion_xyzw`` the hand frame's orientation, z the approach, y the closing
direction.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from explorer.exceptions import InvalidInputError, MapFormatError
from explorer.io.free_space import FreeSpace
from explorer.io.map_io import SCHEMA, atomic_write, load_map
from explorer.map.voxel_map import VoxelMap
from robots.hand import PandaHandGeometry, panda_hand_geometry

_SQRT3_2 = 0.8660254037844386
_LOCALIZED = 1
_Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class GraspOptions:
    """Options of :func:`plan_grasps`.

    Attributes:
        friction_angle: largest angle [rad] between a normal and the grasp line.
        jaw_clearance: least gap [m] between each open pad and its contact.
        stop_margin: the closing sweep is checked up to this far [m] short of each
            contact (the contact voxels themselves are not free).
        approach_distance: length [m] of the straight approach along hand z.
        approach_angles: tilts [rad] of the approach from straight down towards
            horizontal, about the closing axis (0 top-down, +-pi/2 from the side).
        depth_offsets: shifts [m] of the TCP along the approach from the pair's
            midpoint (positive: deeper).
        table_height: z [m] of the table top.
        table_clearance: surface points this close [m] to the table are the
            table; hand parts outside the target volume must clear it by this [m].
        free_outside_target: treat space outside the target volume (above the
            table) as free: the target volume holds the object by construction.
        max_candidates: keep at most this many, best first.
        dedupe_distance: a candidate this close [m] to a better one ...
        dedupe_angle: ... with approach and closing axes within this [rad] is dropped.
    """

    friction_angle: float = np.deg2rad(25.0)
    jaw_clearance: float = 0.008
    stop_margin: float = 0.003
    approach_distance: float = 0.05
    approach_angles: tuple[float, ...] = tuple(np.deg2rad([0.0, 45.0, -45.0, 90.0, -90.0]))
    depth_offsets: tuple[float, ...] = (0.0, 0.006, -0.006)
    table_height: float = 0.0
    table_clearance: float = 0.004
    free_outside_target: bool = True
    max_candidates: int = 50
    dedupe_distance: float = 0.008
    dedupe_angle: float = np.deg2rad(15.0)

    def __post_init__(self) -> None:
        for name in ("jaw_clearance", "stop_margin", "approach_distance", "table_clearance",
                     "dedupe_distance", "dedupe_angle"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise InvalidInputError(f"GraspOptions.{name} must be finite and >= 0, got {v!r}")
        if not 0 < self.friction_angle < np.pi / 2:
            raise InvalidInputError(
                "GraspOptions.friction_angle must lie in (0, pi/2) [rad], "
                f"got {self.friction_angle}"
            )
        if self.max_candidates < 0 or not self.approach_angles:
            raise InvalidInputError("GraspOptions needs max_candidates >= 0 and an approach angle")


@dataclass(frozen=True)
class SurfacePoint:
    """A localized contact set as a point of the object's surface.

    Attributes:
        set_id: index of the set in the map's ``set_*`` arrays.
        position: centroid [m] (world) of its voxels.
        normal: estimated outward unit normal of the surface.
        voxels: voxels in the set.
    """

    set_id: int
    position: tuple[float, float, float]
    normal: tuple[float, float, float]
    voxels: int


@dataclass(frozen=True)
class GraspCandidate:
    """A parallel-jaw grasp that passed every free-space check.

    Attributes:
        position: grasp centre = TCP [m] (world).
        quaternion_xyzw: hand orientation (z approach, y closing).
        width: jaw opening before closing [m].
        score: ranking score in [0, 1] (higher is better).
        reason: why it was kept.
        contacts: the two surface points' set ids.
        contact_separation: distance [m] between the two contacts along the closing axis.
        approach: unit approach direction (hand z, world).
        closing: unit closing direction (hand y, world).
        checked_voxels: voxels tested free for it.
    """

    position: tuple[float, float, float]
    quaternion_xyzw: tuple[float, float, float, float]
    width: float
    score: float
    reason: str
    contacts: tuple[int, int]
    contact_separation: float
    approach: tuple[float, float, float]
    closing: tuple[float, float, float]
    checked_voxels: int = 0

    @property
    def rotation(self) -> NDArray[np.float64]:
        """Hand orientation as a 3x3 rotation matrix (columns x, y, z of the hand)."""
        y = np.asarray(self.closing)
        z = np.asarray(self.approach)
        return np.column_stack([np.cross(y, z), y, z])

    def hand_origin(self, tcp: float | None = None) -> NDArray[np.float64]:
        """World position [m] of the hand frame (``tcp`` [m] behind the TCP along z)."""
        d = panda_hand_geometry().tcp if tcp is None else tcp
        return np.asarray(self.position) - d * np.asarray(self.approach)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready form (the grasps.json entry)."""
        d = asdict(self)
        d["contacts"] = list(self.contacts)
        for k in ("position", "quaternion_xyzw", "approach", "closing"):
            d[k] = [float(v) for v in d[k]]
        return d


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


def _quaternion(R: NDArray[np.float64]) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a rotation matrix."""
    m = R
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s]
    a = np.asarray(q)
    a /= np.linalg.norm(a)
    if a[3] < 0:
        a = -a
    return (float(a[0]), float(a[1]), float(a[2]), float(a[3]))


def _load(source: str | Path | VoxelMap, arrays: Mapping[str, NDArray] | None
          ) -> tuple[VoxelMap, Mapping[str, NDArray]]:
    if isinstance(source, VoxelMap):
        return source, (arrays or {})
    if not isinstance(source, str | Path):
        raise InvalidInputError(f"a map is a path to map.npz or a VoxelMap, got {type(source)}")
    p = Path(source)
    if p.suffix.lower() != ".npz":
        raise MapFormatError(
            f"{p}: unknown map format {p.suffix or '(no suffix)'!r}; expected a {SCHEMA} .npz"
        )
    return load_map(p)


def localized_surface(
    vmap: VoxelMap, arrays: Mapping[str, NDArray], options: GraspOptions | None = None
) -> tuple[list[SurfacePoint], int]:
    """The localized sets of a map as surface points, and how many lay on the table.

    Raises:
        MapFormatError: the ``set_*`` arrays are inconsistent.
    """
    opt = options or GraspOptions()
    keys = ("set_status", "set_offsets", "set_voxels", "set_normals")
    if not all(k in arrays for k in keys):
        return [], 0
    status = np.asarray(arrays["set_status"]).reshape(-1)
    offsets = np.asarray(arrays["set_offsets"]).reshape(-1)
    voxels = np.asarray(arrays["set_voxels"]).reshape(-1)
    normals = np.asarray(arrays["set_normals"], dtype=np.float64).reshape(-1, 3)
    n = len(status)
    if len(offsets) != n + 1 or len(normals) != n or (n and offsets[-1] != len(voxels)):
        raise MapFormatError(
            f"contact-set arrays disagree: {n} statuses, {len(offsets)} offsets, "
            f"{len(normals)} normals, {len(voxels)} voxels"
        )
    g = vmap.grid
    total = int(np.prod(np.asarray(g.shape, dtype=np.int64)))
    out: list[SurfacePoint] = []
    on_table = 0
    for i in range(n):
        nrm = normals[i]
        keys_i = voxels[offsets[i]:offsets[i + 1]]
        if status[i] != _LOCALIZED or len(keys_i) == 0 or not np.all(np.isfinite(nrm)):
            continue
        if np.any(keys_i < 0) or np.any(keys_i >= total):
            raise MapFormatError(f"contact set {i} has voxel keys outside the target grid")
        c = g.centers(g.unlinear(keys_i)).mean(axis=0)
        nrm = nrm / np.linalg.norm(nrm)
        low = c[2] - opt.table_height
        if low < opt.table_clearance or (low < 4 * opt.table_clearance and nrm[2] > 0.866):
            on_table += 1
            continue
        out.append(SurfacePoint(i, _tuple(c), _tuple(nrm), len(keys_i)))
    return out, on_table


def _tuple(v: ArrayLike) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=np.float64).reshape(3)
    return (float(a[0]), float(a[1]), float(a[2]))


class RegionChecker:
    """Tests hand-frame boxes at a hand pose against the known-free space.

    The map's free space is read once through :meth:`FreeSpace.is_free` at
    every voxel centre; a box is then tested column by column (voxel columns
    along z, prefix sums of the not-free voxels), which tests exactly the voxels
    whose centres lie in the box grown by half a voxel diagonal.

    Args:
        free: the map's free space.
        options: the table and the prior outside the target volume.
    """

    def __init__(self, free: FreeSpace, options: GraspOptions) -> None:
        self.free = free
        self.options = options
        g = free.map.grid
        self._grid = g
        self._lo = g.origin_array
        self._hi = g.upper
        self._res = g.resolution
        nx, ny, nz = g.shape
        zc = self._lo[2] + (np.arange(nz) + 0.5) * self._res
        blocked = np.empty(g.shape, dtype=np.int32)
        for i in range(nx):  # one x slab at a time keeps the point arrays small
            xs = self._lo[0] + (i + 0.5) * self._res
            ys = self._lo[1] + (np.arange(ny) + 0.5) * self._res
            pts = np.stack(np.broadcast_arrays(xs, ys[:, None], zc[None, :]), axis=-1)
            blocked[i] = ~free.is_free(pts.reshape(-1, 3)).reshape(ny, nz)
        self._prefix = np.zeros((nx, ny, nz + 1), dtype=np.int32)
        np.cumsum(blocked, axis=2, out=self._prefix[:, :, 1:])

    def _columns(self, R: NDArray, p: NDArray, center: NDArray, half: NDArray
                 ) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Columns (i, j) and voxel ranges k_lo..k_hi (inclusive) inside the grown box."""
        g = self._grid
        H = half + self._res * _SQRT3_2
        cw = R @ center + p
        ext = np.abs(R) @ H
        lo = np.maximum(g.index_of(cw - ext)[0], 0)
        hi = np.minimum(g.index_of(cw + ext)[0] + 1, np.asarray(g.shape))
        if np.any(hi <= lo):
            e = np.empty(0, np.int64)
            return e, e, e, e
        gi, gj = np.meshgrid(np.arange(lo[0], hi[0]), np.arange(lo[1], hi[1]), indexing="ij")
        ii, jj = gi.ravel(), gj.ravel()
        xy = np.stack([self._lo[0] + (ii + 0.5) * self._res, self._lo[1] + (jj + 0.5) * self._res,
                       np.zeros(len(ii))], axis=1)
        A = (xy - p) @ R - center  # local coordinates at z = 0; they move by b per unit z
        b = R[2, :]
        zlo = np.full(len(ii), -np.inf)
        zhi = np.full(len(ii), np.inf)
        for a in range(3):
            if abs(b[a]) < 1e-12:
                out = np.abs(A[:, a]) > H[a]
                zlo[out], zhi[out] = np.inf, -np.inf
                continue
            t1 = (-H[a] - A[:, a]) / b[a]
            t2 = (H[a] - A[:, a]) / b[a]
            zlo = np.maximum(zlo, np.minimum(t1, t2))
            zhi = np.minimum(zhi, np.maximum(t1, t2))
        nz = g.shape[2]
        with np.errstate(invalid="ignore"):
            klo = np.clip(np.ceil((zlo - self._lo[2]) / self._res - 0.5), 0, nz)
            khi = np.clip(np.floor((zhi - self._lo[2]) / self._res - 0.5), -1, nz - 1)
        ok = np.isfinite(zlo) & np.isfinite(zhi) & (khi >= klo)
        return ii[ok], jj[ok], klo[ok].astype(np.int64), khi[ok].astype(np.int64)

    def box_voxels(self, R: NDArray, p: NDArray, center: NDArray, half: NDArray) -> NDArray:
        """Indices (n, 3) of every grid voxel that may overlap a box at hand pose ``R``, ``p``.

        The box is ``center``, ``half`` [m] in the hand frame.
        """
        ii, jj, klo, khi = self._columns(R, p, center, half)
        n = khi - klo + 1
        k = np.repeat(klo - np.cumsum(n) + n, n) + np.arange(int(n.sum()))
        return np.stack([np.repeat(ii, n), np.repeat(jj, n), k], axis=1)

    def check(self, R: NDArray, p: NDArray, center: NDArray, half: NDArray) -> tuple[str, int]:
        """``("", n)`` if the box is free (``n`` voxels tested), else the failing reason."""
        corners = (np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T * half + center)
        world = corners @ R.T + p
        outside = np.any(world < self._lo) or np.any(world > self._hi)
        if outside:
            if not self.options.free_outside_target:
                return "outside target volume", 0
            if world[:, 2].min() < self.options.table_height + self.options.table_clearance:
                return "below table clearance", 0
        ii, jj, klo, khi = self._columns(R, p, center, half)
        n = int(np.sum(khi - klo + 1))
        if n and np.any(self._prefix[ii, jj, khi + 1] - self._prefix[ii, jj, klo]):
            return "not free", n
        return "", n


def _swept(center: NDArray, half: NDArray, axis: int, lo: float, hi: float
           ) -> tuple[NDArray, NDArray]:
    """Box ``center``/``half`` swept along hand ``axis`` by offsets ``lo``..``hi`` [m]."""
    c = center.copy()
    h = half.copy()
    c[axis] += (lo + hi) / 2.0
    h[axis] += (hi - lo) / 2.0
    return c, h


def hand_regions(
    width: float, stop_width: float, options: GraspOptions, geometry: PandaHandGeometry
) -> list[tuple[str, NDArray, NDArray]]:
    """Regions (name, centre, half extents in the hand frame [m]) a grasp must find free.

    The hand frame here is centred at the TCP. Palm and fingers open at
    ``width`` swept back along -z by the approach distance; each finger's boxes
    swept along y from ``width`` to ``stop_width``.
    """
    out = []
    for box, c, h in geometry.parts(width):
        c = c - np.array([0.0, 0.0, geometry.tcp])
        out.append((f"approach:{box.name}", *_swept(c, h, 2, -options.approach_distance, 0.0)))
        if box.side:
            shift = -box.side * (width - stop_width) / 2.0
            lo, hi = min(shift, 0.0), max(shift, 0.0)
            out.append((f"closing:{box.name}", *_swept(c, h, 1, lo, hi)))
    # cheap finger checks first, the big palm last
    out.sort(key=lambda r: float(np.prod(r[2])))
    return out


def _approach_frames(u: NDArray, angles: Sequence[float]) -> list[NDArray]:
    """Hand rotations with y = ``u`` and z turned from straight down by each angle."""
    down = -_Z - (-_Z @ u) * u
    if np.linalg.norm(down) < 0.2:  # closing axis (nearly) vertical: no top/side approach
        return []
    down /= np.linalg.norm(down)
    side = np.cross(u, down)
    out = []
    for a in angles:
        z = np.cos(a) * down + np.sin(a) * side
        out.append(np.column_stack([np.cross(u, z), u, z]))
    return out


@dataclass(frozen=True)
class HandPose:
    """A hand pose on an antipodal pair of surface points, before any free-space check.

    Attributes:
        contacts: indices of the two surface points (in the list given).
        rotation: hand orientation (columns x, y = closing, z = approach).
        tcp: grasp centre [m] (world).
        width: jaw opening before closing [m].
        separation: distance [m] between the two surface points.
        antipodality: how far inside the friction cone both normals are, in [0, 1].
        centring: one less the contacts' offset across the pads over the pad's half width.
        line_cos: cosine of the larger angle between a normal and the grasp line.
    """

    contacts: tuple[int, int]
    rotation: NDArray[np.float64]
    tcp: NDArray[np.float64]
    width: float
    separation: float
    antipodality: float
    centring: float
    line_cos: float


def hand_poses(
    surface: Sequence[SurfacePoint],
    options: GraspOptions,
    geometry: PandaHandGeometry,
    rejected: dict[str, int] | None = None,
) -> Iterator[HandPose]:
    """Every hand pose on an antipodal pair whose contacts lie on the pads, pair by pair.

    Pairs too wide for the hand, and poses whose contacts miss the pads, are
    counted in ``rejected`` (by reason). Nothing here reads the map: the
    free-space checks are :func:`plan`'s.
    """
    opt = options
    rejected = {} if rejected is None else rejected
    cos_f = np.cos(opt.friction_angle)
    pad_half_x = float(geometry.pad_half[0])
    pad_half_z = float(geometry.pad_half[2])
    pos = np.array([s.position for s in surface]).reshape(-1, 3)
    nrm = np.array([s.normal for s in surface]).reshape(-1, 3)
    for i in range(len(surface)):
        for j in range(i + 1, len(surface)):
            d = pos[j] - pos[i]
            dist = float(np.linalg.norm(d))
            if dist < 1e-9:
                continue
            u = d / dist
            qa, qb = float(-nrm[i] @ u), float(nrm[j] @ u)
            if min(qa, qb) < cos_f:
                continue
            width = dist + 2 * opt.jaw_clearance
            if width > geometry.max_opening:
                rejected["too wide"] = rejected.get("too wide", 0) + 1
                continue
            antipodal = (min(qa, qb) - cos_f) / (1.0 - cos_f)
            mid = (pos[i] + pos[j]) / 2.0
            for R in _approach_frames(u, opt.approach_angles):
                for depth in opt.depth_offsets:
                    tcp = mid + depth * R[:, 2]
                    # the contacts must lie on the pads: offsets across them in x and z
                    off = (np.stack([pos[i], pos[j]]) - tcp) @ R
                    cx = float(np.abs(off[:, 0]).max())
                    if cx > pad_half_x or float(np.abs(off[:, 2]).max()) > pad_half_z:
                        rejected["contacts off the pads"] = rejected.get(
                            "contacts off the pads", 0) + 1
                        continue
                    yield HandPose((i, j), R, tcp, float(width), dist, float(antipodal),
                                   1.0 - cx / pad_half_x, min(qa, qb))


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
    vmap, arr = _load(source, arrays)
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
        i, j = pose.contacts
        if (i, j) != last_pair:
            pairs += 1
            last_pair = (i, j)
            regions = hand_regions(pose.width, pose.separation + 2 * opt.stop_margin, opt,
                                   geometry)
        R, tcp = pose.rotation, pose.tcp
        why, n = "", 0
        for name, c, h in regions:
            why, k = checker.check(R, tcp, c, h)
            n += k
            if why:
                why = f"{name.split(':')[0]} {why}"
                break
        if why:
            rejected[why] = rejected.get(why, 0) + 1
            continue
        z = R[:, 2]
        top = max(0.0, float(-z @ _Z))
        score = 0.6 * pose.antipodality + 0.25 * top + 0.15 * pose.centring
        si, sj = surface[i], surface[j]
        angle = np.degrees(np.arccos(np.clip(-np.dot(si.normal, sj.normal), -1, 1)))
        tilt = np.degrees(np.arccos(np.clip(-z @ _Z, -1, 1)))
        reason = (
            f"antipodal sets {si.set_id} & {sj.set_id} "
            f"({pose.separation * 1e3:.1f} mm apart, normals {180 - angle:.0f} deg from "
            f"opposite, within {np.degrees(np.arccos(pose.line_cos)):.0f} deg of the grasp "
            f"line); approach {tilt:.0f} deg from vertical: palm, fingers, "
            f"{opt.approach_distance * 1e3:.0f} mm approach and closing sweep "
            f"in Empty voxels ({n} checked)"
            + ("; beyond the target volume: vision prior" if opt.free_outside_target else "")
        )
        found.append(GraspCandidate(
            _tuple(tcp), _quaternion(R), float(pose.width), float(score), reason,
            (si.set_id, sj.set_id), pose.separation, _tuple(z), _tuple(R[:, 1]), n,
        ))
    kept = _dedupe(sorted(found, key=lambda c: -c.score), opt)[: opt.max_candidates]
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


def _dedupe(cands: list[GraspCandidate], opt: GraspOptions) -> list[GraspCandidate]:
    cos_a = np.cos(opt.dedupe_angle)
    kept: list[GraspCandidate] = []
    for c in cands:
        p, z, y = np.asarray(c.position), np.asarray(c.approach), np.asarray(c.closing)
        if any(
            np.linalg.norm(p - np.asarray(k.position)) < opt.dedupe_distance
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


def write_grasps(
    cands: Sequence[GraspCandidate],
    out_dir: str | Path,
    source: str | Path | VoxelMap | None = None,
) -> tuple[Path, Path]:
    """Write ``grasps.json`` (list, best first) and ``grasps.png`` into ``out_dir``.

    ``source`` (the map) draws the contact voxels behind the grasps.
    Returns the two paths.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jpath = out / "grasps.json"
    text = json.dumps([c.to_json() for c in cands], indent=1).encode()
    atomic_write(jpath, lambda f: f.write(text))
    ppath = out / "grasps.png"
    vmap = None
    if isinstance(source, VoxelMap):
        vmap = source
    elif source is not None:
        vmap = _load(source, None)[0]
    _draw(cands, ppath, vmap)
    return jpath, ppath


def _draw(cands: Sequence[GraspCandidate], path: Path, vmap: VoxelMap | None) -> None:
    """Top (x-y) and side (x-z) views: contact voxels, and each grasp's jaws and approach."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 5))
    views = ((0, 1, "top view", "y [m]"), (0, 2, "side view", "z [m]"))
    contact = np.empty((0, 3))
    if vmap is not None:
        from explorer.map.voxel_map import State

        ijk = vmap.voxels_in_state(State.CONTACT)
        contact = vmap.grid.centers(ijk) if len(ijk) else contact
    for ax, (a, b, title, ylabel) in zip(axes, views, strict=True):
        if len(contact):
            ax.scatter(contact[:, a], contact[:, b], s=1, c="0.6", label="Contact voxels")
        for rank, c in reversed(list(enumerate(cands[:10]))):
            p = np.asarray(c.position)
            y = np.asarray(c.closing) * c.width / 2
            z = np.asarray(c.approach) * 0.04
            color = plt.cm.viridis(rank / 10)
            ax.plot([p[a] - y[a], p[a] + y[a]], [p[b] - y[b], p[b] + y[b]], "-o", c=color,
                    ms=3, lw=2 if rank == 0 else 1)
            ax.annotate("", (p[a], p[b]), (p[a] - z[a], p[b] - z[b]),
                        arrowprops={"arrowstyle": "->", "color": color})
            ax.update_datalim([(p[a] - z[a], p[b] - z[b])])  # keep the arrow's tail in view
            ax.text(p[a], p[b], str(rank + 1), fontsize=7)
        ax.autoscale_view()
        ax.set_title(title)
        ax.set_xlabel("x [m]")
        ax.set_ylabel(ylabel)
        ax.set_aspect("equal", adjustable="datalim")
    fig.suptitle(f"{len(cands)} grasp candidates (jaws at open width; arrows: approach)"
                 if cands else "no grasp candidates")
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
