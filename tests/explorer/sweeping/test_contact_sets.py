"""Contact-set extent against its numpy reference."""

import numpy as np

from explorer.sweeping.contact_sets import (
    eccentricities,
    eccentricities_reference,
    sheet_within,
    span_of,
    span_reference,
    span_within,
)


def test_span_matches_reference_and_threshold_decision():
    rng = np.random.default_rng(4)
    for n in (0, 1, 2, 7, 300):
        pts = rng.uniform(-0.03, 0.03, (n, 3))
        ref = span_reference(pts)
        assert span_of(pts) == ref
        for thr in (ref * 0.9, ref, ref * 1.1 + 1e-12):
            within, s = span_within(pts, thr)
            assert within == (ref <= thr)
            if within:
                assert s == ref
            else:
                assert s > thr


def test_eccentricities_match_reference():
    rng = np.random.default_rng(5)
    for n in (0, 1, 2, 7, 300):
        pts = rng.uniform(-0.03, 0.03, (n, 3))
        ecc = eccentricities(pts)
        ref = eccentricities_reference(pts)
        assert ecc.shape == (n,)
        np.testing.assert_allclose(ecc, ref, rtol=0, atol=1e-15)
        if n > 1:  # the largest eccentricity is the span, the smallest at least half of it
            assert np.isclose(ecc.max(), span_of(pts), rtol=0, atol=1e-15)
            assert ecc.min() >= 0.5 * span_of(pts) - 1e-15
    line = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [4.0, 0.0, 0.0]])
    assert eccentricities(line).tolist() == [4.0, 3.0, 2.0, 4.0]


def test_a_sheet_is_measured_against_what_a_flat_contact_leaves():
    res = 0.001
    grid = np.stack(np.meshgrid(np.arange(10), np.arange(10), indexing="ij"), -1).reshape(-1, 2)
    one = np.column_stack([grid * res, np.zeros(len(grid))])  # one layer, z = 0
    two = np.vstack([one, one + np.array([0.0, 0.0, res])])  # two layers
    z = np.array([0.0, 0.0, 1.0])
    assert sheet_within(one, z, 0.0, 0.0, res)
    assert not sheet_within(two, z, 0.0, 0.0, res)  # a layer more than flat
    assert sheet_within(two, z, res, 0.0, res)  # ... within a threshold of a voxel
    # a margin widens the band a flat contact leaves by two margins
    assert sheet_within(two, z, 0.0, 0.5 * res, res)
    assert not sheet_within(two, z, 0.0, 0.49 * res, res)
    # a plane along a tilted normal passes through a staircase of voxels, whose
    # centres spread over up to |n|_1 voxels along it: |n|_1 - 1 more than one layer
    n = np.array([0.0, -np.sin(0.35), np.cos(0.35)])  # the plane z = y tan(0.35)
    tan = np.tan(0.35)  # every voxel whose cube the plane passes through
    stair = np.array([(i * res, j * res, k * res) for i, j in grid
                      for k in range(round((j - 0.5) * tan), round((j + 0.5) * tan) + 1)])
    extent = float((stair @ n).max() - (stair @ n).min())
    assert extent > res  # a threshold of one voxel on the extent alone refuses it
    assert sheet_within(stair, n, res, 0.0, res)
    assert not sheet_within(np.vstack([stair, stair + np.array([0.0, 0.0, res])]), n, res,
                            0.0, res)  # a layer more
    assert not sheet_within(stair, np.full(3, np.nan), 10 * res, 0.0, res)
