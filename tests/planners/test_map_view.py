import numpy as np
import pytest

from planners.exceptions import MapViewError
from planners.map_view import EMPTY, POSSIBLE_CONTACT, UNEXPLORED, MapSnapshot, MapView
from planners.testing import DenseMapView


def test_dense_view_satisfies_the_protocol():
    assert isinstance(DenseMapView((0, 0, 0), (0.1, 0.1, 0.1), 0.01), MapView)


def test_snapshot_lookup_frontier_and_open_sets():
    v = DenseMapView((0, 0, 0), (0.05, 0.05, 0.05), 0.01)
    v.states[0] = EMPTY
    v.states[4, 4, 4] = POSSIBLE_CONTACT
    s = MapSnapshot.of(v)
    assert s.states_at_points([[0.005, 0.005, 0.005], [1.0, 1.0, 1.0]]).tolist() == [
        EMPTY, UNEXPLORED]
    assert np.all(s.index_of(s.frontier_points())[:, 0] == 1)
    np.testing.assert_allclose(s.open_points(), [[0.045, 0.045, 0.045]])
    assert not s.states.flags.writeable
    v.states[:] = EMPTY  # the snapshot is a copy
    assert s.states[1, 0, 0] == UNEXPLORED


def test_bad_views_are_rejected():
    v = DenseMapView((0, 0, 0), (0.05, 0.05, 0.05), 0.01)
    v.states[0, 0, 0] = 7
    with pytest.raises(MapViewError):
        MapSnapshot.of(v)
