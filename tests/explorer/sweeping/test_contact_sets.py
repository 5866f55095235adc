"""Contact-set extent against its numpy reference."""

import numpy as np

from explorer.sweeping.contact_sets import span_of, span_reference, span_within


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
