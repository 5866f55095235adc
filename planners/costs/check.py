"""``check_cost``: what every cost function must do, for plug-in authors to run on their own class.

Like Gymnasium's ``utils/env_checker.py: check_env``: it builds the cost, binds it to
the arm on a representative map (:meth:`planners.testing.DenseMapView.object_scene`)
and evaluates :meth:`~planners.costs.base.CostFunction.density` on a seeded batch of
arm configurations within the joint limits: half drawn uniformly, half near
configurations that put the distal link on the map's open-set and frontier voxels
(where map-reading costs vary). It raises
:class:`~planners.exceptions.CostCheckError` with every check that failed:

1. a non-empty ``name``; ``describe()`` returns a str;
2. the density has shape (n,), is finite, >= 0 and >= the class's ``lower_bound``;
3. ``constant_density``, when not None, equals every density value;
4. the same states give the same values twice (deterministic);
5. (when deterministic) a state's density does not depend on the other states of its
   batch (the batch's halves and single states agree with the whole batch to
   :data:`BATCH_TOLERANCE`), and a batch of one state works.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planners.costs.base import CostContext, CostFunction, StateBatch
from planners.costs.registry import cost_class
from planners.exceptions import CostCheckError, OptionsError
from planners.geometry import READY_Q, ArmGeometry
from planners.map_view import MapSnapshot
from planners.testing import DenseMapView
from planners.validity import ValidityChecker
from robots.kinematics import FingerArmKinematics

#: Largest difference [1/rad], relative to ``max(1, |density|)``, allowed between a
#: state's density in the whole batch and in a smaller batch (float rounding only).
BATCH_TOLERANCE = 1e-12
#: Map voxels of each kind (open set, frontier) the distal link is placed on by IK.
_TARGETS_PER_KIND = 4
#: Spread [rad] of the seeded perturbations around the on-map configurations.
_NEAR_SPREAD = 0.05
#: Single states evaluated alone against the whole batch.
_SINGLES = 8


@functools.lru_cache(maxsize=1)
def _scene() -> tuple[CostContext, NDArray[np.float64]]:
    """The representative context and configurations (k, 7) [rad] with the distal on the map.

    Built once per process: the arm's kinematics and covers and the map's distance
    fields take about two seconds.
    """
    kinematics = FingerArmKinematics()
    geometry = ArmGeometry(kinematics)
    checker = ValidityChecker(geometry, MapSnapshot.of(DenseMapView.object_scene()))
    context = CostContext.of(checker)
    snap = context.snapshot
    rng = np.random.default_rng(0)
    down = geometry.distal_pose(READY_Q[None])[0]  # the finger pointing down
    on_map = []
    for points in (snap.open_points(), snap.frontier_points()):
        for p in points[rng.choice(len(points), _TARGETS_PER_KIND, replace=False)]:
            pose = down.copy()
            pose[:3, 3] = p
            # success is not needed: the best attempt is within the limits and near p
            on_map.append(kinematics.ik(kinematics.spec.DISTAL, pose, READY_Q).q)
    return context, np.array(on_map)


def _states(context: CostContext, on_map: NDArray[np.float64], n: int,
            seed: int) -> NDArray[np.float64]:
    """``n`` seeded configurations (n, 7) [rad] within the joint limits."""
    lo, hi = context.geometry.lower, context.geometry.upper
    rng = np.random.default_rng(seed)
    k = n // 2
    near = on_map[rng.integers(len(on_map), size=n - k)]
    near = np.clip(near + rng.normal(0.0, _NEAR_SPREAD, near.shape), lo, hi)
    return np.concatenate([rng.uniform(lo, hi, (k, 7)), near])


def _build(cost: str | type[CostFunction] | CostFunction) -> tuple[CostFunction, str]:
    """The cost instance to check and its label for messages."""
    obj = cost_class(cost) if isinstance(cost, str) else cost
    if isinstance(obj, CostFunction):
        return obj, obj.name or type(obj).__qualname__
    label = getattr(obj, "__qualname__", repr(obj))
    if not (isinstance(obj, type) and issubclass(obj, CostFunction)):
        raise CostCheckError(label, [f"{obj!r} is not a CostFunction subclass or instance"])
    try:
        return obj(), obj.name or label
    except Exception as exc:  # a plug-in may raise anything; the author wants it reported
        raise CostCheckError(label, [f"it does not build with default arguments: "
                                     f"{type(exc).__name__}: {exc}"]) from exc


def _density(cost: CostFunction, q: NDArray[np.float64], context: CostContext,
             what: str, problems: list[str]) -> NDArray[np.float64] | None:
    """The raw density of the states ``q`` as float64 (n,), or None (with a problem) if not."""
    try:
        d = np.asarray(cost.density(StateBatch(q.copy(), context)), dtype=np.float64)
    except Exception as exc:  # a plug-in may raise anything; the author wants it reported
        problems.append(f"density of {what} raised {type(exc).__name__}: {exc}")
        return None
    if d.shape != (len(q),):
        problems.append(f"density of {what} has shape {d.shape}, expected ({len(q)},)")
        return None
    return d


def _values(cost: CostFunction, d: NDArray[np.float64], problems: list[str]) -> None:
    """Checks 2 and 3 on the densities ``d`` of one batch."""
    finite = np.isfinite(d)
    if not finite.all():
        problems.append(f"density is not finite at {np.count_nonzero(~finite)} of {len(d)} "
                        f"states (first {float(d[~finite][0])!r})")
    low = float(d[finite].min()) if finite.any() else 0.0
    if low < 0.0:
        problems.append(f"density is negative at {np.count_nonzero(d < 0.0)} of {len(d)} "
                        f"states (min {low!r})")
    floor = float(cost.lower_bound)
    if floor > 0.0 and low < floor:
        problems.append(f"density goes below lower_bound = {floor!r} (min {low!r})")
    constant = cost.constant_density
    if constant is not None and not np.all(d == constant):
        bad = d[d != constant]
        problems.append(f"constant_density = {constant!r} but the density is {float(bad[0])!r} "
                        f"at {len(bad)} of {len(d)} states")


def _independent(cost: CostFunction, q: NDArray[np.float64], d: NDArray[np.float64],
                 context: CostContext, problems: list[str]) -> None:
    """Check 5: halves and single states of the batch agree with the whole batch."""
    half = len(q) // 2
    parts = [(slice(0, half), "the first half"), (slice(half, len(q)), "the second half")]
    parts += [(slice(i, i + 1), f"a batch of one state (state {i})")
              for i in range(min(_SINGLES, len(q)))]
    differ = []
    for sl, what in parts:
        sub = _density(cost, q[sl], context, what, problems)
        if sub is None:
            return
        if np.any(np.abs(sub - d[sl]) > BATCH_TOLERANCE * np.maximum(1.0, np.abs(d[sl]))):
            differ.append(what)
    if differ:
        problems.append(f"density depends on the other states of its batch: "
                        f"{', '.join(differ)} differ from the whole batch by more than "
                        f"{BATCH_TOLERANCE:g}")


def check_cost(cost: str | type[CostFunction] | CostFunction, states: int = 64,
               seed: int = 0) -> dict[str, Any]:
    """Check a cost function as every cost function must pass.

    Args:
        cost: a class, an instance, or a name the registry resolves (``module:Class``
            included); a class is built with its default arguments.
        states: arm configurations in the batch (an integer >= 2).
        seed: the batch's seed.

    Returns:
        ``{"cost": name, "states": n, "density_min": .., "density_max": ..}`` [1/rad].

    Raises:
        CostCheckError: every check that failed, one line each.
        UnknownCostError: ``cost`` is a name nobody answers to.
        OptionsError: ``states`` is not an integer >= 2.
    """
    if not (isinstance(states, int | np.integer) and states >= 2):
        raise OptionsError("states", states, "an integer >= 2")
    built, label = _build(cost)
    problems: list[str] = []
    name = getattr(built, "name", None)
    if not isinstance(name, str) or not name:
        problems.append(f"the cost has no 'name' (a non-empty str class attribute), got {name!r}")
    try:
        text = built.describe()
        if not isinstance(text, str):
            problems.append(f"describe() returned {type(text).__name__}, not a str")
    except Exception as exc:  # a plug-in may raise anything; the author wants it reported
        problems.append(f"describe() raised {type(exc).__name__}: {exc}")
    context, on_map = _scene()
    q = _states(context, on_map, int(states), seed)
    try:
        built.bind(context)
    except Exception as exc:  # a plug-in may raise anything; the author wants it reported
        raise CostCheckError(label, [*problems, f"bind raised {type(exc).__name__}: {exc}"]
                             ) from exc
    d = _density(built, q, context, f"a batch of {len(q)} states", problems)
    if d is not None:
        _values(built, d, problems)
        again = _density(built, q, context, "the same batch again", problems)
        if again is not None and not np.array_equal(again, d, equal_nan=True):
            change = float(np.nanmax(np.abs(again - d)))
            problems.append("density is not deterministic: the same batch gave other values "
                            f"the second time (largest change {change!r})")
        elif again is not None:  # with values that change anyway, smaller batches prove nothing
            _independent(built, q, d, context, problems)
    if problems:
        raise CostCheckError(label, problems)
    assert d is not None  # no problem means the batch was evaluated
    return {"cost": name, "states": len(q), "density_min": float(d.min()),
            "density_max": float(d.max())}
