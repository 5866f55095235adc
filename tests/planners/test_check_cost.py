"""``check_cost``: every built-in passes; each broken cost fails with its problem named."""

from typing import ClassVar

import numpy as np
import pytest

from planners import check_cost
from planners.costs import CostFunction, WeightedSum, available_costs, cost_class, parse_cost
from planners.exceptions import CostCheckError, OptionsError, UnknownCostError


class Honest(CostFunction):
    """A correct cost that reads each state alone (the broken ones below derive from it)."""

    name: ClassVar[str] = "honest"

    def density(self, batch):
        return 1.0 + np.sin(batch.q[:, 0]) ** 2


class Negative(Honest):
    name = "negative"

    def density(self, batch):
        return super().density(batch) - 1.5


class BatchMean(Honest):
    name = "batch_mean"

    def density(self, batch):
        d = super().density(batch)
        return d / d.mean()


class LyingConstant(Honest):
    name = "lying_constant"

    @property
    def constant_density(self):
        return 1.0


class Nameless(Honest):
    name = ""


class Random(Honest):
    name = "random"

    def density(self, batch):
        return np.random.default_rng().uniform(0.0, 1.0, len(batch))


class NeedsTwo(Honest):
    name = "needs_two"

    def density(self, batch):
        return np.abs(batch.q[:, 0] - batch.q[1, 0])


class WrongShape(Honest):
    name = "wrong_shape"

    def density(self, batch):
        return np.ones((len(batch), 1))


class BelowItsBound(Honest):
    name = "below_its_bound"
    lower_bound = 1.5


class Everything(BatchMean):
    """No name, a describe() that is not a str, negative, batch-dependent, lying constant."""

    name = ""

    def describe(self):
        return 3

    @property
    def constant_density(self):
        return 0.5

    def density(self, batch):
        return -super().density(batch)


@pytest.mark.parametrize("cost", [*available_costs(),
                                  parse_cost("narrowing=5,frontier=1,clearance=2,path_length")])
def test_every_builtin_cost_passes(cost):
    report = check_cost(cost)
    built = cost_class(cost)() if isinstance(cost, str) else cost
    assert report["cost"] == built.name and report["states"] == 64
    assert built.lower_bound <= report["density_min"] <= report["density_max"]
    if built.name in ("narrowing", "frontier", "clearance", "weighted_sum"):
        assert report["density_min"] < report["density_max"]  # the batch exercises it


def test_a_correct_plugin_passes_as_class_instance_and_module_path():
    reports = [check_cost(Honest), check_cost(Honest()),
               check_cost(f"{__name__}:Honest", states=9, seed=4)]
    assert [r["cost"] for r in reports] == ["honest"] * 3
    assert reports[2]["states"] == 9
    assert reports[0] == check_cost(Honest)  # the report repeats from its seed


@pytest.mark.parametrize(("cost", "problem"), [
    (Negative, "density is negative at"),
    (BatchMean, "density depends on the other states of its batch"),
    (LyingConstant, "constant_density = 1.0 but the density is"),
    (Nameless, "the cost has no 'name'"),
    (Random, "density is not deterministic"),
    (NeedsTwo, "density of a batch of one state (state 0) raised IndexError"),
    (WrongShape, "density of a batch of 64 states has shape (64, 1), expected (64,)"),
    (BelowItsBound, "density goes below lower_bound = 1.5"),
])
def test_a_broken_cost_fails_naming_its_one_problem(cost, problem):
    with pytest.raises(CostCheckError) as err:
        check_cost(cost)
    assert len(err.value.problems) == 1, err.value.problems
    assert err.value.problems[0].startswith(problem)
    assert problem in str(err.value)
    assert err.value.plugin == (cost.name or cost.__qualname__)


def test_every_problem_is_listed_at_once():
    with pytest.raises(CostCheckError) as err:
        check_cost(Everything)
    starts = ["the cost has no 'name'", "describe() returned int, not a str",
              "density is negative at 64 of 64 states", "constant_density = 0.5 but",
              "density depends on the other states of its batch"]
    assert len(err.value.problems) == len(starts), err.value.problems
    for line, start in zip(err.value.problems, starts, strict=True):
        assert line.startswith(start)
        assert line in str(err.value)


def test_what_is_not_a_cost_is_refused():
    with pytest.raises(CostCheckError, match="not a CostFunction subclass or instance"):
        check_cost(dict)  # type: ignore[arg-type]
    with pytest.raises(CostCheckError, match="does not build with default arguments"):
        check_cost(WeightedSum)
    with pytest.raises(UnknownCostError, match="did you mean 'narrowing'"):
        check_cost("narowing")
    with pytest.raises(OptionsError) as err:
        check_cost(Honest, states=1)
    assert err.value.name == "states" and err.value.value == 1
