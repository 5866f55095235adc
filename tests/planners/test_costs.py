"""Must hold for every cost function; registry, CLI spec and validation."""

import numpy as np
import pytest

from planners.costs import (
    CostContext,
    CostFunction,
    StateBatch,
    available_costs,
    make_cost,
    parse_cost,
)
from planners.exceptions import CostSpecError, CostValueError, UnknownCostError
from planners.geometry import READY_Q
from planners.planner import PlannerOptions


class NaNCost(CostFunction):
    name = "nan_cost"

    def density(self, batch):
        out = np.ones(len(batch))
        out[-1] = np.nan
        return out


class NegativeCost(CostFunction):
    name = "negative_cost"

    def density(self, batch):
        return -np.ones(len(batch))


@pytest.fixture(scope="module")
def context(checker):
    return CostContext.of(checker)


@pytest.fixture(scope="module")
def batch(context, start):
    q = start + np.random.default_rng(0).normal(0.0, 0.3, (200, 7))
    return StateBatch(q, context)


def test_builtins_are_registered():
    assert {"path_length", "narrowing", "frontier", "clearance"} <= set(available_costs())


@pytest.mark.parametrize("name", ["path_length", "narrowing", "frontier", "clearance"])
def test_every_cost_is_finite_non_negative_and_batched(name, context, batch):
    c = make_cost(name)
    c.bind(context)
    d = c.checked_density(batch)
    assert d.shape == (len(batch),)
    assert np.all(np.isfinite(d)) and np.all(d >= c.lower_bound)
    # batched evaluation equals one state at a time
    one = np.array([c.checked_density(StateBatch(q[None], context))[0] for q in batch.q[:10]])
    np.testing.assert_allclose(one, d[:10])


def test_narrowing_rewards_sweeping_the_open_set(context, goals):
    c = make_cost("narrowing")
    c.bind(context)
    far = StateBatch(READY_Q[None], context)  # the finger far above the target volume
    on_set = StateBatch(goals, context)  # pad/tip goals hold open-set voxels
    assert c.checked_density(far)[0] == 1.0
    assert c.checked_density(on_set).min() < 1.0


def test_unknown_cost_lists_the_available_ones():
    with pytest.raises(UnknownCostError) as err:
        make_cost("narowing")
    assert "narrowing" in str(err.value) and "path_length" in str(err.value)


def test_module_class_path(context, batch):
    c = make_cost("planners.costs.path_length:PathLength")
    c.bind(context)
    assert c.checked_density(batch)[0] == 1.0
    with pytest.raises(UnknownCostError):
        make_cost("planners.costs.path_length:Nope")


def test_parse_weighted_spec(context, batch):
    w = parse_cost("narrowing=5,frontier=1,path_length=1")
    w.bind(context)
    assert [c.name for _, c in w.terms] == ["narrowing", "frontier", "path_length"]
    assert w.floor == 1.0
    d = w.checked_density(batch)
    assert np.all(d >= 1.0) and np.all(d <= 7.0)
    assert parse_cost("path_length").constant_density == 1.0
    for bad in ["", "narrowing=x", "narrowing=-1", "path_length,path_length", "a=inf"]:
        with pytest.raises((CostSpecError, UnknownCostError)):
            parse_cost(bad)


@pytest.mark.parametrize("cost", [NaNCost(), NegativeCost()])
def test_bad_cost_values_raise_naming_the_cost(planner, scene, start, goals, cost):
    with pytest.raises(CostValueError) as err:
        planner.plan(scene, start, goals, cost=cost,
                     options=PlannerOptions(planner="rrtstar", time_budget=0.3))
    assert err.value.cost == cost.name
