import numpy as np
import pytest

from planners.edt import distance_to_mask, distance_to_mask_reference


@pytest.mark.parametrize("shape", [(1, 1, 1), (7, 5, 9), (1, 6, 3), (12, 12, 12)])
@pytest.mark.parametrize("density", [0.0, 0.02, 0.3])
def test_edt_matches_brute_force(shape, density):
    rng = np.random.default_rng(sum(shape))
    mask = rng.random(shape) < density
    a = distance_to_mask(mask, 0.004)
    b = distance_to_mask_reference(mask, 0.004)
    assert np.array_equal(np.isinf(a), np.isinf(b))
    np.testing.assert_allclose(a[np.isfinite(a)], b[np.isfinite(b)], atol=1e-12)
