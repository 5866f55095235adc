"""Must hold for every cost function; registry, CLI spec and validation."""

import hashlib
from pathlib import Path

import numpy as np
import pytest

from planners.costs import (
    Clearance,
    CostContext,
    CostFunction,
    Frontier,
    Narrowing,
    PathLength,
    StateBatch,
    WeightedSum,
    available_costs,
    make_cost,
    parse_cost,
)
from planners.exceptions import CostSpecError, CostValueError, OptionsError, UnknownCostError
from planners.geometry import READY_Q
from planners.planner import PlannerOptions
from robots.kinematics import IkResult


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


def test_frontier_rewards_the_distal_link_in_frontier_voxels(planner, checker, context):
    c = make_cost("frontier")
    c.bind(context)
    # beside the object's +y face, under its PossibleContact top: Unexplored voxels touching
    # Empty ones there; READY_Q holds the finger above the target volume
    on = _finger_down_at(planner, (0.5, 0.036, 0.075))
    assert on.success and checker.is_valid(on.q)  # a state the planner may visit
    batch = StateBatch(np.array([on.q, READY_Q]), context)
    assert batch.distal_points[1, :, 2].min() > context.snapshot.upper[2]
    n = batch.distal_count(context.frontier)
    assert n[0] > 0 and n[1] == 0  # distal samples in frontier voxels
    d = c.checked_density(batch)
    assert d[0] < d[1]


def test_clearance_penalises_rigid_links_near_non_empty_voxels(planner, checker, context):
    c = make_cost("clearance")
    c.bind(context)
    # the finger down beside the object's +x face: the proximal link near its top shell
    near = _finger_down_at(planner, (0.55, 0.0, 0.06))
    assert near.success and checker.is_valid(near.q)
    batch = StateBatch(np.array([near.q, READY_Q]), context)
    gap = batch.rigid_clearance.min(axis=1)  # [m]
    assert 0.0 < gap[0] < c.distance < gap[1]  # near: inside the margin; READY_Q: beyond it
    d = c.checked_density(batch)
    assert d[0] > d[1]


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


#: Distal-link centres [m] (finger pointing down) whose IK solutions seed the recorded batch:
#: beside the object (frontier), over its open top shell, near it (clearance), above it, at
#: the Unexplored slab and far off.
_RECORDED_TARGETS = [(0.5, 0.036, 0.075), (0.536, 0.0, 0.07), (0.55, 0.0, 0.06),
                     (0.5, 0.0, 0.11), (0.39, 0.0, 0.05), (0.45, -0.05, 0.03)]
#: sha256 of the float64 bytes of the recorded batch's q, then of each cost's densities on
#: it, recorded at b840001 (before narrowing/frontier shared a base class). A change to a
#: cost's arithmetic shows here as a changed digest; a changed q digest means the batch
#: itself moved (IK or the default finger), not the costs.
#: Recorded on the costs before they were refactored; ``clearance`` (and the sum holding it)
#: recorded again when the cylinders' sphere covers were tightened (spacing R/4, 853f196),
#: which moves every rigid sphere's clearance by design.
_RECORDED_SHA256 = {
    "q": "a1c012429853ebd95e3443be4488bd6691377382922f26b14e75a0a4f9cd5a6b",
    "path_length": "8e50a375541f1046f8939daa8d1574a488708d072829f1a0c31054a3fbc222de",
    "narrowing": "0ef740a7537c638afbcf28f0a873d62d7b3c57c4f5b930b43d4a38e273e2dc87",
    "frontier": "65e1815c24b5c99ca2ac26444d78f1370a38762612c168282f1afa92f405157b",
    "clearance": "d9286577900723680d606d783b8804e00ec17ebccfe52257b53fa715bd79178e",
    "narrowing=5,frontier=1,clearance=2,path_length=1":
        "6637e278a467a7aaf73e222cbae2c44077c066dfbc3a3298d99f08fe291eedb2",
}


def _finger_down_at(planner, xyz) -> IkResult:
    """IK for the distal link's centre at ``xyz`` [m], pointing down as at READY_Q."""
    pose = planner.geometry.distal_pose(READY_Q[None])[0]
    pose[:3, 3] = xyz
    return planner.kinematics.ik(planner.kinematics.spec.DISTAL, pose, READY_Q)


def _recorded_batch(planner, context) -> StateBatch:
    """128 states: 16 seeded perturbations of each target's IK solution, 32 uniform ones."""
    g = planner.geometry
    seeds = [_finger_down_at(planner, xyz).q for xyz in _RECORDED_TARGETS]
    rng = np.random.default_rng(7)
    near = np.repeat(np.array(seeds), 16, axis=0) + rng.normal(0.0, 0.02, (96, 7))
    return StateBatch(np.concatenate([near, rng.uniform(g.lower, g.upper, (32, 7))]), context)


def _sha256(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a, dtype="<f8").tobytes()).hexdigest()


#: The recorded batch's q itself (its digest is ``_RECORDED_SHA256["q"]``). The batch is
#: built from IK solutions, and IK solves with LAPACK, whose OpenBLAS kernel is chosen by
#: the CPU: on an AVX-512 machine the rebuilt q differs from the AVX2 recording in the last
#: bit (8.9e-16 rad at most, measured; OPENBLAS_CORETYPE=Haswell gives the recorded bits).
#: The costs are bit-identical on the recorded q on both; so they are checked on it.
_RECORDED_Q = Path(__file__).parents[1] / "data" / "recorded_cost_batch_q.npy"


def test_densities_are_bit_identical_to_the_recorded_ones(planner, context):
    """Every built-in cost gives, to the bit, the densities recorded before the refactor."""
    q = np.load(_RECORDED_Q)
    rebuilt = _recorded_batch(planner, context).q
    assert np.abs(rebuilt - q).max() <= 1e-12  # the batch has not moved (IK, the finger)
    batch = StateBatch(q, context)
    got = {"q": _sha256(batch.q)}
    for spec in list(_RECORDED_SHA256)[1:]:
        cost = parse_cost(spec) if "=" in spec else make_cost(spec)
        cost.bind(context)
        d = cost.checked_density(batch)
        if spec in ("narrowing", "frontier", "clearance"):  # the batch exercises each cost
            assert 0 < np.count_nonzero(d < 1.0) < len(d), spec
        got[spec] = _sha256(d)
    assert got == _RECORDED_SHA256


@pytest.mark.parametrize(("build", "option", "value"), [
    (lambda: Narrowing(saturation=0.0), "saturation", 0.0),
    (lambda: Narrowing(saturation=float("nan")), "saturation", float("nan")),
    (lambda: Frontier(saturation=-1.0), "saturation", -1.0),
    (lambda: Clearance(distance=0.0), "distance", 0.0),
    (lambda: Clearance(distance=-0.01), "distance", -0.01),
    (lambda: WeightedSum([]), "terms", []),
    (lambda: WeightedSum([(1.0, PathLength()), (-2.0, Frontier())]), "weight of frontier", -2.0),
    (lambda: WeightedSum([(float("inf"), Clearance())]), "weight of clearance", float("inf")),
])
def test_bad_cost_arguments_raise_options_error_with_name_and_value(build, option, value):
    with pytest.raises(OptionsError) as err:
        build()
    assert err.value.name == option
    np.testing.assert_equal(err.value.value, value)  # NaN equals NaN here
    assert option in str(err.value) and repr(err.value.value) in str(err.value)
