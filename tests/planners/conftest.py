"""Shared fixtures: one planner (covers precomputed once), the representative scene."""

import numpy as np
import pytest

from planners.bench import bench_start
from planners.goals import GoalOptions, goal_configurations
from planners.planner import JointSpacePlanner
from planners.testing import DenseMapView


@pytest.fixture(scope="session")
def planner() -> JointSpacePlanner:
    return JointSpacePlanner()


@pytest.fixture(scope="session")
def scene() -> DenseMapView:
    return DenseMapView.object_scene()


@pytest.fixture(scope="session")
def checker(planner, scene):
    return planner.checker(scene)


@pytest.fixture(scope="session")
def start(planner) -> np.ndarray:
    return bench_start(planner)


@pytest.fixture(scope="session")
def goals(planner, checker, start) -> np.ndarray:
    g = goal_configurations(planner.kinematics, checker, start, GoalOptions(seed=3))
    assert len(g.q) >= 2
    return g.q
