"""The sweeper: the paper's Fig. 2/3 cases in a one-layer map, and soundness properties."""

import numpy as np
import pytest

from explorer.evaluation.solids import Solid
from explorer.evaluation.soundness import strict_soundness_violations
from explorer.exceptions import InvalidInputError
from explorer.map.voxel_map import Grid, State, VoxelMap
from explorer.sweeping.contact_sets import ContactSet, SetStatus
from explorer.sweeping.sweeper import Sweeper, SweeperOptions
from robots.exceptions import InvalidPoseError
from robots.poses import make_pose, random_rotation, rotation_about
from robots.shapes import Box
from tests.explorer.helpers import OBJECTS, separation

# dyadic voxels make exact touching exact in floating point
R_ = 2.0**-10
FINGER = Box((60 * R_, 20 * R_, 20 * R_))


def planar_map(half: int = 96) -> VoxelMap:
    """One layer of voxels (centres at z = 0) around the origin."""
    return VoxelMap(Grid((-half * R_, -half * R_, -0.5 * R_), R_, (2 * half, 2 * half, 1)))


def pad_pose(point, theta: float, along: float = 0.0) -> np.ndarray:
    """Finger pose whose pad (its -y face) passes through ``point`` at angle ``theta``.

    The pad runs along (cos, sin) of theta; the finger body lies on the side of
    (-sin, cos). ``along`` shifts the finger along its axis. 0 and -90 deg are exact.
    """
    if theta == 0.0:
        R = np.eye(3)
    elif theta == -np.pi / 2:
        R = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    else:
        R = rotation_about([0, 0, 1], theta)
    p = np.asarray(point, float) + R[:, 0] * along + R[:, 1] * (10 * R_)
    return make_pose(R, p)


def block_solid() -> Solid:
    """A block filling x < 0, y < 0 (its corner at the origin)."""
    return Solid(Box((0.4, 0.4, 0.1)), make_pose(None, [-0.2, -0.2, 0.0]), "block")


def test_fig3a_a_corner_narrows_to_a_single_voxel():
    vmap = planar_map()
    sw = Sweeper(vmap, {"distal": FINGER}, ["distal"],
                 SweeperOptions(margin=0.0, reopen_distance=None))  # fmt: skip
    first = sw.update({"distal": pad_pose([0, 0, 0], np.deg2rad(-30))}, True, 0.0)
    assert first.opened == 0
    angles = [*np.deg2rad(np.arange(-31, -90, -1)), -np.pi / 2,
              *np.deg2rad(np.arange(-89, 0, 1)), 0.0]  # fmt: skip
    t = 0.0
    for along in (0.0, -20 * R_, 20 * R_):  # roll about the corner, pad centred and off-centre
        for th in angles:
            t += 0.01
            sw.update({"distal": pad_pose([0, 0, 0], th, along)}, True, t)
    (s,) = sw.sets
    assert s.initial_size > 100
    assert s.status is SetStatus.LOCALIZED
    # exactly the voxel that holds the corner: [-1, 0] x [-1, 0] voxels from the origin
    assert vmap.grid.unlinear(s.voxels).tolist() == [[95, 95, 0]]
    assert vmap.states_at([[95, 95, 0]]).tolist() == [State.CONTACT]
    assert strict_soundness_violations(vmap, [block_solid()]) == 0
    # the normal of a localized contact points out of the object, into the finger side
    assert s.normal is not None and s.normal[0] > 0 and s.normal[1] > 0


def test_fig3c_a_flat_face_under_the_pad_stays_a_bounding_surface():
    vmap = planar_map()
    sw = Sweeper(vmap, {"distal": FINGER}, ["distal"],
                 SweeperOptions(margin=0.0, reopen_distance=None))  # fmt: skip
    start = np.array([-60 * R_, 0.0, 0.0])
    for k in range(25, 0, -1):  # approach from above: no contact yet
        sw.update({"distal": pad_pose(start + np.array([0, k * R_, 0]), 0.0)}, False, -0.01 * k)
    slide = [*range(0, -26, -1), *range(-25, 26)]  # slide the pad along the top face
    for i, x in enumerate(np.asarray(slide) * R_):
        sw.update({"distal": pad_pose(start + np.array([x, 0, 0]), 0.0)}, True, 0.01 * i)
    (s,) = sw.sets
    assert s.status is SetStatus.OPEN
    ijk = vmap.grid.unlinear(s.voxels)
    # what is left is the top layer of the block under the first pad position:
    # an outer bound 60 voxels long, which no pad motion can narrow
    layer = ijk[ijk[:, 1] == 95]
    # the block's top layer under the first pad position (voxels -90..-31 from the
    # origin) stays, plus at most one voxel at each end through the pad's end corners
    assert set(range(6, 66)) <= set(layer[:, 0].tolist()) <= set(range(5, 67))
    # elsewhere only voxels that met the finger at a single corner point are left
    assert len(ijk) - len(layer) <= 4
    sw.close_bounding(s.id, t=1.0)
    assert s.status is SetStatus.BOUNDING
    assert s.normal is not None and s.normal[1] > 0.99  # the pad's face: the object's +y
    assert np.all(vmap.states_at(ijk) == State.POSSIBLE_CONTACT)
    assert sw.stats()["contact_sets_bounding"] == 1
    with pytest.raises(InvalidInputError, match="not open"):
        sw.close_bounding(s.id)


def test_the_radius_rule_paints_only_voxels_near_every_other_one():
    """Under ``contact_radius`` the corner roll of Fig. 3a localizes as the span rule does.

    At no step is a voxel Contact that lies farther than the radius from another one.
    """
    r = 1.5 * R_
    vmap = planar_map()
    sw = Sweeper(vmap, {"distal": FINGER}, ["distal"],
                 SweeperOptions(margin=0.0, reopen_distance=None, contact_radius=r))  # fmt: skip
    sw.update({"distal": pad_pose([0, 0, 0], np.deg2rad(-30))}, True, 0.0)
    angles = [*np.deg2rad(np.arange(-31, -90, -1)), -np.pi / 2,
              *np.deg2rad(np.arange(-89, 0, 1)), 0.0]  # fmt: skip
    t = 0.0
    g = vmap.grid
    for along in (0.0, -20 * R_, 20 * R_):
        for th in angles:
            t += 0.01
            sw.update({"distal": pad_pose([0, 0, 0], th, along)}, True, t)
            (s,) = sw.sets
            c = g.centers(g.unlinear(s.voxels))
            states = vmap.states_at(g.unlinear(s.voxels))
            far = np.linalg.norm(c[:, None] - c[None], axis=2).max(axis=1) > r + 1e-12
            # a voxel farther than r from some other one of the set is never Contact
            assert not np.any(states[far] == State.CONTACT)
            # the set localizes as soon as one voxel is near all the others, and those are
            if s.status is SetStatus.LOCALIZED:
                assert (~far).any() and np.all(states[~far] == State.CONTACT)
            else:
                assert far.all()
    (s,) = sw.sets
    assert s.status is SetStatus.LOCALIZED
    assert g.unlinear(s.voxels).tolist() == [[95, 95, 0]]
    assert vmap.states_at([[95, 95, 0]]).tolist() == [State.CONTACT]
    assert strict_soundness_violations(vmap, [block_solid()]) == 0


@pytest.mark.parametrize("radius", [None, 1.5 * R_])
def test_a_short_pad_sheet_is_contact_only_under_the_span_rule(radius):
    """A 20-voxel pad pressed flat on a face: a patch the span rule localizes.

    The paper's 40 mm span calls the whole sheet Contact; the radius rule none of it (no
    voxel is within 1.5 voxels of all the others), and closes it as a bounding surface.
    """
    pad = Box((20 * R_, 20 * R_, 20 * R_))
    vmap = planar_map()
    sw = Sweeper(vmap, {"distal": pad}, ["distal"],
                 SweeperOptions(margin=0.0, reopen_distance=None, contact_radius=radius))
    start = np.array([-30 * R_, 0.0, 0.0])
    for k in range(25, 0, -1):  # approach from above: no contact yet
        sw.update({"distal": pad_pose(start + np.array([0, k * R_, 0]), 0.0)}, False, -0.01 * k)
    sw.update({"distal": pad_pose(start, 0.0)}, True, 0.0)
    (s,) = sw.sets
    contact = vmap.voxels_in_state(State.CONTACT)
    if radius is None:
        assert s.status is SetStatus.LOCALIZED and len(contact) == s.size >= 20
    else:
        assert s.status is SetStatus.BOUNDING and len(contact) == 0 and s.size >= 20
        assert s.span is not None and 19 * R_ <= s.span <= 0.040
        assert s.normal is not None and s.normal[1] > 0.99  # the face's outward normal, +y
        assert np.all(vmap.states_at(vmap.grid.unlinear(s.voxels)) == State.POSSIBLE_CONTACT)
        assert sw.stats()["contact_sets_bounding"] == 1


def tip_pose(point, phi: float, side: int) -> np.ndarray:
    """Finger whose end-face corner sits on ``point``, axis at ``phi`` above +x.

    ``side`` = +1 puts the body on the (-sin, cos) side of the axis, -1 on the other.
    """
    c, s = (0.0, 1.0) if phi == np.pi / 2 else (np.cos(phi), np.sin(phi))  # 90 deg exact
    u = np.array([c, s, 0.0])
    w = np.array([-s, c, 0.0]) * side
    R = np.stack([u, w, np.cross(u, w)], axis=1)
    return make_pose(R, np.asarray(point) + u * (30 * R_) + w * (10 * R_))


def test_fig3d_fingertip_tracing_localizes_a_flat_face():
    vmap = planar_map()
    opts = SweeperOptions(margin=0.0, reopen_distance=None)
    sw = Sweeper(vmap, {"distal": FINGER}, ["distal"], opts)
    point = [-40 * R_, 0.0, 0.0]  # on the block's top face, far from its corner
    onset = tip_pose(point, np.deg2rad(60), +1)
    approach = (onset[:3, 0] + onset[:3, 1]) / np.sqrt(2.0)  # down the axis and onto the face
    for k in range(25, 0, -1):  # approach: no contact yet
        T = onset.copy()
        T[:3, 3] += approach * k * R_
        sw.update({"distal": T}, False, -0.01 * k)
    sw.update({"distal": onset}, True, 0.0)
    # pivot about the tip: one side of the finger down to 10 deg, then the other side
    angles = [np.deg2rad(a) for a in range(61, 9, -1)] + [np.pi / 2]
    poses = [tip_pose(point, a, +1) for a in angles[::-1]]
    poses += [tip_pose(point, a, -1) for a in [np.pi / 2, *np.deg2rad(range(91, 171))]]
    for i, T in enumerate(poses):
        sw.update({"distal": T}, True, 0.01 * (i + 1))
    (s,) = sw.sets
    assert s.status is SetStatus.LOCALIZED
    ijk = vmap.grid.unlinear(s.voxels)
    assert 1 <= len(ijk) <= 2
    assert s.span is not None and s.span <= R_ + 1e-12
    assert s.normal is not None and s.normal[1] > 0.9  # the top face's outward normal, +y
    # only the block's top-layer voxels at the touched point remain
    assert set(ijk[:, 1].tolist()) == {95}
    assert set(ijk[:, 0].tolist()) <= {55, 56}
    assert strict_soundness_violations(vmap, [block_solid()]) == 0


def test_a_set_that_empties_entirely_is_a_false_contact():
    vmap = planar_map()
    sw = Sweeper(vmap, {"distal": FINGER}, ["distal"], SweeperOptions(margin=0.0))
    T = pad_pose([0.02, 0.03, 0.0], 0.3)
    sw.update({"distal": T}, True, 0.0)  # a "contact" in free space
    for k in range(1, 40):  # the finger then passes through everywhere around it
        for th in np.linspace(0, 2 * np.pi, 13):
            c = np.array([0.02, 0.03 + 10 * R_, 0.0]) + 12 * R_ * np.array(
                [np.cos(th), np.sin(th), 0.0]) * (k / 39)  # fmt: skip
            sw.update({"distal": make_pose(rotation_about([0, 0, 1], 0.3 + th), c)}, False, k)
    assert sw.sets[0].status is SetStatus.FALSE
    assert sw.stats()["false_contacts"] == 1


def _two_link_finger():
    proximal = Box((0.02, 0.02, 0.04))
    distal = Box((0.02, 0.02, 0.06))
    offset = make_pose(None, [0.0, 0.0, 0.055])  # distal centre in the proximal frame
    return proximal, distal, offset


@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_random_non_penetrating_paths_never_empty_the_object(name):
    """Seeded random finger walks that never penetrate the object never empty it.

    Non-penetration is checked exactly with fcl. No voxel holding any part of the
    object becomes Empty, and every set opened within the margin of the object
    keeps the voxel of the touched point.
    """
    rng = np.random.default_rng(sum(map(ord, name)))
    obj_shape = OBJECTS[name]
    obj = Solid(obj_shape, make_pose(random_rotation(rng), [0.0, 0.0, 0.0]), name)
    vmap = VoxelMap.from_bounds([-0.12] * 3, [0.12] * 3, 0.001)
    proximal, distal, offset = _two_link_finger()
    margin = 0.0005
    sw = Sweeper(vmap, {"proximal": proximal, "distal": distal}, ["distal"],
                 SweeperOptions(margin=margin, reopen_distance=0.002))  # fmt: skip
    witnesses: dict[int, np.ndarray] = {}

    def clear(T):
        Td = T @ offset
        return (separation(proximal, T, obj_shape, obj.pose),
                separation(distal, Td, obj_shape, obj.pose), Td)  # fmt: skip

    t = 0.0
    for _walk in range(4):
        while True:  # a start pose clear of the object, near it
            d = rng.normal(size=3)
            Td = make_pose(random_rotation(rng), d / np.linalg.norm(d) * rng.uniform(0.05, 0.07))
            T = Td @ np.linalg.inv(offset)
            if min(clear(T)[:2]) > 0.002:
                break
        for _ in range(150):
            step = make_pose(rotation_about(rng.normal(size=3), rng.normal(0, 0.06)),
                             rng.normal(0, 0.0025, 3))  # fmt: skip
            # drift towards the object so that contacts happen
            pull = make_pose(None, -(T @ offset)[:3, 3] * 0.05)
            cand = pull @ T @ step
            sp, sd, Td = clear(cand)
            if sp <= 0.0 or sd <= 0.0:
                # blocked: bisect the translation towards the object to end up touching
                lo_f, hi_f, found = 0.0, 1.0, None
                for _ in range(14):
                    f = 0.5 * (lo_f + hi_f)
                    trial = T.copy()
                    trial[:3, 3] += f * (cand[:3, 3] - T[:3, 3])
                    sp, sd, _ = clear(trial)
                    if sp <= 0.0 or sd <= 0.0:
                        hi_f = f
                    else:
                        lo_f, found = f, trial
                        if sd <= margin / 2:
                            break
                if found is None:
                    continue
                cand = found
                sp, sd, Td = clear(cand)
            T = cand
            t += 0.01
            in_contact = sd <= margin / 2
            r = sw.update({"proximal": T, "distal": Td}, in_contact, t)
            if r.opened is not None and in_contact:
                import fcl

                from tests.explorer.helpers import fcl_geometry

                res = fcl.DistanceResult()
                fcl.distance(
                    fcl.CollisionObject(fcl_geometry(distal), fcl.Transform(Td[:3, :3], Td[:3, 3])),
                    fcl.CollisionObject(fcl_geometry(obj_shape),
                                        fcl.Transform(obj.pose[:3, :3], obj.pose[:3, 3])),
                    fcl.DistanceRequest(enable_nearest_points=True), res,
                )  # fmt: skip
                witnesses[r.opened] = np.asarray(res.nearest_points[1])
    assert strict_soundness_violations(vmap, [obj]) == 0
    assert witnesses, "the walks never touched the object: the test would prove nothing"
    g = vmap.grid
    for sid, point in witnesses.items():
        s = sw.sets[sid]
        assert s.status is not SetStatus.FALSE
        key = g.linear(g.index_of(point))
        # the touched point lies on a voxel face at worst: one of the voxels around it
        jitter = np.array(np.meshgrid(*[[-1e-7, 1e-7]] * 3)).reshape(3, -1).T
        near = g.linear(g.index_of(point + jitter))
        assert np.isin(np.union1d(key, near), s.voxels).any()


def test_bad_input_is_refused_and_changes_nothing():
    vmap = planar_map(16)
    sw = Sweeper(vmap, {"distal": FINGER}, ["distal"])
    before = vmap.dense().copy()
    bad = [
        np.full((4, 4), np.nan),
        make_pose(np.diag([1.0, 1.0, 1.1]), [0, 0, 0]),
        make_pose(np.diag([1.0, 1.0, -1.0]), [0, 0, 0]),
        np.eye(3),
    ]
    for T in bad:
        with pytest.raises(InvalidPoseError):
            sw.update({"distal": T}, True, 0.0)
    with pytest.raises(InvalidInputError, match="no pose"):
        sw.update({}, True, 0.0)
    np.testing.assert_array_equal(vmap.dense(), before)
    assert sw.sets == ()
    with pytest.raises(InvalidInputError, match="sensing"):
        Sweeper(vmap, {"distal": FINGER}, ["tip"])
    with pytest.raises(InvalidInputError, match="margin"):
        SweeperOptions(margin=float("nan"))


def test_tip_margin_spares_the_tip_out_of_contact_and_not_in_contact():
    """Out of contact the tip's last ``tip_margin`` empties nothing; in contact it does."""
    res = 0.001
    finger = Box((0.02, 0.02, 0.06))  # tip at local z = +30 mm
    down = make_pose(rotation_about([1, 0, 0], np.pi), [0.0, 0.0, 0.0])  # tip at z = -30 mm

    def lowest_empty(tip: float, in_contact: bool) -> float:
        vmap = VoxelMap(Grid((-0.02, -0.02, -0.04), res, (40, 40, 80)))
        sw = Sweeper(vmap, {"distal": finger}, ["distal"],
                     SweeperOptions(margin=0.0002, tip_margin=tip, reopen_distance=None))
        sw.update({"distal": down}, in_contact=in_contact)
        ijk = np.argwhere(vmap.dense(np.zeros(3, np.int64), np.array(vmap.grid.shape))
                          == State.EMPTY)
        return float(vmap.grid.centers(ijk)[:, 2].min())

    # the tip face at z = -30 mm, shrunk by the 0.2 mm margin to -29.8 mm: the lowest
    # voxel wholly above it is [-29, -28] mm; a 1.2 mm tip margin (face at -28.6 mm)
    # spares that one too, but only out of contact
    assert lowest_empty(0.0, False) == pytest.approx(-0.0285)
    assert lowest_empty(0.0012, False) == pytest.approx(-0.0275)
    assert lowest_empty(0.0012, True) == pytest.approx(-0.0285)
    with pytest.raises(InvalidInputError, match="tip_margin"):
        Sweeper(VoxelMap(Grid((0, 0, 0), res, (4, 4, 4))), {"distal": finger}, ["distal"],
                SweeperOptions(tip_margin=0.06))
    with pytest.raises(InvalidInputError, match="tip_margin"):
        SweeperOptions(tip_margin=-0.001)


def _pad_on_block(thickness: float | None, clear_above: bool) -> Sweeper:
    """The pad pressed flat on the block's face y = 0 (one layer), after clearing above it.

    Clearing: the finger swept y in [2, 40] voxels out of contact first (or did not).
    """
    vmap = planar_map()
    sw = Sweeper(vmap, {"distal": FINGER}, ["distal"],
                 SweeperOptions(margin=0.0, reopen_distance=None, span_threshold=100 * R_,
                                thickness_threshold=thickness))  # fmt: skip
    t = 0.0
    if clear_above:
        for y in range(2, 22, 2):
            for x in (-12, 0, 12):
                t += 0.01
                sw.update({"distal": make_pose(None, [x * R_, (y + 10) * R_, 0.0])}, False, t)
    sw.update({"distal": pad_pose([0, 0, 0], 0.0)}, True, t + 0.01)
    return sw


def test_a_set_localizes_by_its_thickness_along_the_normal_only_once_it_is_a_line():
    thick = 2 * R_
    # a fresh map: the set holds the whole outline of the finger, 20 voxels deep along
    # the pad's normal; its span (63 voxels) alone would localize it
    fresh = _pad_on_block(thick, clear_above=False).sets[0]
    assert fresh.status is SetStatus.OPEN
    assert _pad_on_block(None, clear_above=False).sets[0].status is SetStatus.LOCALIZED
    # the space above the pad cleared first: the set is the row along the pad, a line
    cleared = _pad_on_block(thick, clear_above=True)
    s = cleared.sets[0]
    assert s.status is SetStatus.LOCALIZED
    centres = cleared.map.grid.centers(cleared.map.grid.unlinear(s.voxels))
    np.testing.assert_allclose(s.normal, [0.0, 1.0, 0.0], atol=1e-6)
    assert np.ptp(centres[:, 1]) <= thick + 1e-12 and np.ptp(centres[:, 0]) > 50 * R_


def test_the_thickness_threshold_is_checked():
    with pytest.raises(InvalidInputError, match="thickness_threshold"):
        SweeperOptions(thickness_threshold=-1.0)


def _tilted_pad(clear_from: int, margin: float) -> ContactSet:
    """A pad tilted 20 deg pressed on a plane, after sweeping the space above it.

    The finger (1 mm voxels, 20 x 20 x 60 mm) lies with its pad (the -x face) on a
    plane through the origin tilted 20 deg from the grid's axes. Before the contact
    it swept out of contact the space from ``clear_from`` mm off the pad outwards,
    the finger's width and more to either side and past both ends.
    """
    res = 0.001
    vmap = VoxelMap(Grid((-0.07, -0.04, -0.05), res, (140, 80, 100)))
    finger = Box((0.020, 0.020, 0.060))
    R = rotation_about([0, 1, 0], np.deg2rad(70.0))  # z along the plane, x off it
    off, along, across = R[:, 0], R[:, 2], R[:, 1]
    sw = Sweeper(vmap, {"distal": finger}, ["distal"],
                 SweeperOptions(margin=margin, reopen_distance=None, span_threshold=0.1,
                                thickness_threshold=2 * res))  # fmt: skip
    t = 0.0
    for k in range(clear_from, 24, 2):
        for a in (-0.02, 0.0, 0.02):
            for b in (-0.016, 0.0, 0.016):
                t += 0.01
                p = (0.010 + 0.001 * k) * off + a * along + b * across
                sw.update({"distal": make_pose(R, p)}, False, t)
    sw.update({"distal": make_pose(R, 0.010 * off)}, True, t + 0.01)  # pad on the plane
    return sw.sets[0]


def test_a_tilted_pad_on_a_cleared_plane_localizes_as_a_sheet():
    # the sheet is a staircase along the tilted pad, 2 margins + |n|_1 voxels thick
    # (about 2.3 mm here): over 2 voxels, but as thin as a flat contact can leave it
    s = _tilted_pad(clear_from=0, margin=0.0005)
    assert s.status is SetStatus.LOCALIZED
    np.testing.assert_allclose(s.normal, rotation_about([0, 1, 0], np.deg2rad(70.0))[:, 0],
                               atol=0.2)
    # the space within 3 mm of the plane left unswept: 3 voxels thicker, still open
    assert _tilted_pad(clear_from=3, margin=0.0005).status is SetStatus.OPEN
