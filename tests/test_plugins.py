"""Must hold for every plug-in kind (planners, costs, strategies): one registry mechanism.

A user's class in a file of their own loads by ``module:Class`` from the current
folder and by an installed entry point, passes its kind's checker, and a
misspelled name gets the same one-line error with the closest name.
"""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from explorer.exceptions import StrategyCheckError, UnknownStrategyError
from explorer.strategies import check_strategy, make_strategy, strategy_class
from planners.algorithms import Algorithm, algorithm
from planners.costs import check_cost, cost_class, parse_cost
from planners.exceptions import CostCheckError, UnknownCostError, UnknownPlannerError
from planners.planner import PlannerOptions
from planners.plugins import UnknownPluginError

ROOT = Path(__file__).parents[1]

COST_FILE = '''
"""A user's cost: prefer states whose distal link is high up."""
import numpy as np
from planners.costs.base import CostFunction

class Height(CostFunction):
    name = "height"

    def density(self, batch):
        z = batch.distal_points[..., 2].mean(axis=1)
        return 1.0 / (1.0 + np.maximum(z, 0.0))
'''

STRATEGY_FILE = '''
"""A user's strategy: go to a pose above the target volume and stop."""
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from explorer.runtime.options import Options
from explorer.runtime.strategy import DONE, Strategy
from robots.poses import make_pose
from sim.control import JointPath


@dataclass(frozen=True)
class HoverOptions(Options):
    height: float = 0.05

    def validate(self):
        self.require_positive("height")


class Hover(Strategy):
    name: ClassVar[str] = "hover"
    options_class = HoverOptions

    def reset(self, ctx, obs):
        self.ctx = ctx
        self.sent = False

    def next_command(self, tick, sweeper):
        if self.sent:
            return DONE if tick.path_done else None
        self.sent = True
        ctx = self.ctx
        top = np.array([0.5 * (ctx.target_lo[0] + ctx.target_hi[0]),
                        0.5 * (ctx.target_lo[1] + ctx.target_hi[1]),
                        ctx.target_hi[2] + self.options.height])
        goal = make_pose(np.diag([1.0, -1.0, -1.0]), top)
        ik = ctx.kinematics.ik(ctx.finger.DISTAL, goal, tick.obs.q_arm)
        return JointPath(ik.q[None, :], max_velocity=ctx.max_joint_velocity)
'''


@pytest.fixture
def user_folder(tmp_path, monkeypatch):
    """A folder of the user's own, as the current folder, holding a cost and a strategy."""
    (tmp_path / "my_cost.py").write_text(COST_FILE)
    (tmp_path / "my_strategy.py").write_text(STRATEGY_FILE)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", str(tmp_path))])
    yield tmp_path
    for name in ("my_cost", "my_strategy"):
        sys.modules.pop(name, None)


def test_a_cost_of_your_own_loads_by_module_class_and_passes_check_cost(user_folder):
    cls = cost_class("my_cost:Height")
    assert cls.name == "height"
    report = check_cost(cls)
    assert report["states"] > 0
    assert "height" in parse_cost("my_cost:Height=2,path_length").describe()


def test_a_strategy_of_your_own_loads_by_module_class_and_passes_check_strategy(user_folder):
    cls = strategy_class("my_strategy:Hover")
    assert cls.name == "hover"
    report = check_strategy(cls, budget=1.0)
    assert report["commands"] == 1
    assert make_strategy("my_strategy:Hover", height=0.02).options.height == 0.02


def test_the_command_line_runs_a_strategy_of_your_own(user_folder):
    argv = ["run", "--strategy", "my_strategy:Hover", "--budget", "3", "--quiet", "--out", "out"]
    r = subprocess.run([sys.executable, "-m", "explorer.cli", *argv], cwd=user_folder,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    episode = json.loads((user_folder / "out" / "episode.json").read_text())
    assert episode["strategy"] == {"name": "hover", "height": 0.05}


def test_a_planner_of_your_own_loads_by_module_attr(user_folder):
    (user_folder / "my_planner.py").write_text(
        "from ompl import geometric as og\n\ndef connect(si):\n    return og.RRTConnect(si)\n")
    a = algorithm("my_planner:connect")
    assert isinstance(a, Algorithm) and a.name == "my_planner:connect"
    PlannerOptions(planner="my_planner:connect")  # accepted where names are checked


def test_a_strategy_that_breaks_the_rules_fails_check_strategy_with_every_reason(user_folder):
    path = "return JointPath(ik.q[None, :], max_velocity=ctx.max_joint_velocity)"
    bad = STRATEGY_FILE.replace(path, "return ik.q")
    (user_folder / "bad_strategy.py").write_text(bad)
    with pytest.raises(StrategyCheckError, match="not a JointPath, a JointSetpoint, None or DONE"):
        check_strategy("bad_strategy:Hover", budget=1.0)


def test_a_cost_that_goes_negative_fails_check_cost(user_folder):
    negative = COST_FILE.replace("return 1.0 / (1.0 + ", "return -1.0 / (1.0 + ")
    (user_folder / "neg_cost.py").write_text(negative)
    with pytest.raises(CostCheckError, match=r"negative|>= 0"):
        check_cost("neg_cost:Height")


@pytest.mark.parametrize(("lookup", "error", "kind", "wrong", "right"), [
    (make_strategy, UnknownStrategyError, "strategy", "scriptd", "scripted"),
    (parse_cost, UnknownCostError, "cost function", "narowing", "narrowing"),
    (lambda name: PlannerOptions(planner=name), UnknownPlannerError, "planner", "rrtstr",
     "rrtstar"),
])
def test_a_misspelled_name_gets_one_line_with_the_closest_name(lookup, error, kind, wrong, right):
    with pytest.raises(error) as err:
        lookup(wrong)
    assert isinstance(err.value, UnknownPluginError)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(f"unknown {kind} {wrong!r}; did you mean {right!r}?; available: ")


@pytest.mark.parametrize(("flags", "kind"), [
    (["run", "--strategy", "scriptd"], "strategy"),
    (["run", "--cost", "narowing"], "cost function"),
    (["bench", "planning", "--planner", "rrtstr"], "planner"),
    (["bench", "episode", "--strategy", "planed"], "strategy"),
])
def test_the_command_line_says_the_same_for_every_kind(flags, kind, tmp_path):
    r = subprocess.run([sys.executable, "-m", "explorer.cli", *flags], cwd=tmp_path,
                       capture_output=True, text=True)
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if not ln.startswith("pybullet build time")]
    assert len(lines) == 1 and lines[0].startswith(f"explorer: error: unknown {kind} ")
    assert "did you mean" in lines[0]
    assert list(tmp_path.iterdir()) == []


def test_installed_entry_points_are_found_for_every_kind(tmp_path, monkeypatch):
    """A package that declares entry points (here a bare dist-info folder) is found by name."""
    (tmp_path / "third_party.py").write_text(COST_FILE + STRATEGY_FILE +
                                             "\nfrom ompl import geometric as og\n"
                                             "def connect(si):\n    return og.RRTConnect(si)\n")
    dist = tmp_path / "third_party-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: third-party\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(textwrap.dedent("""\
        [space_sweeping.costs]
        height = third_party:Height
        [space_sweeping.strategies]
        hover = third_party:Hover
        [space_sweeping.planners]
        connect = third_party:connect
        """))
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        assert cost_class("height").name == "height"
        assert strategy_class("hover").name == "hover"
        assert algorithm("connect").name == "connect"
    finally:
        sys.modules.pop("third_party", None)
