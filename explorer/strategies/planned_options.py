"""Options of the ``planned`` strategy (:mod:`explorer.strategies.planned`)."""

from __future__ import annotations

from dataclasses import dataclass

from explorer.strategies.scripted import ScriptedOptions
from planners.planner import PlannerOptions

#: The default objective: narrow open sets first, then explore, on short paths.
DEFAULT_COST = "narrowing=5,frontier=1,path_length=1"


@dataclass(frozen=True)
class PlannedOptions(ScriptedOptions):
    """Options of ``planned``: the scripted probes' and sites' (:class:`ScriptedOptions`), and more.

    Attributes:
        cost: ``--cost`` spec, a weighted sum of registered or ``module:Class`` cost
            functions (default :data:`DEFAULT_COST`).
        planner: OMPL planner name for the transfers.
        plan_time: OMPL wall-clock budget [s] per transfer query, a backstop: a query
            normally ends after ``plan_checks`` iterations, so an episode repeats
            exactly from its seed in a fresh process (OMPL seeds once per process).
        plan_checks: iterations (termination checks) per transfer query.
        candidates: most candidate probes solved and scored per decision.
        screen: candidates screened by the cost at their start pose per decision.
        forbidden: a cost density [1/rad] at or above this marks a probe start the
            cost forbids.
        follow_step: distance [m] from a localized contact to its follow-up sites.
        follow_limit: most follow-up sites waiting at once (the newest are kept).
        follow_inset: follow-up sites stay this far [m] inside the faces of the
            object's box (past its edges the tip would meet an edge).
        max_attempts: probes at a site after which its still-open sets are closed as
            bounding surfaces.
        cost_resolution: joint step [rad] at which a motion's cost is integrated.
        idle_ticks: control ticks to wait after a decision found no feasible probe.
        transfer_check_step: joint step [rad] at which OMPL transfers are checked
            against the object's box (no point of the finger moves more than about a
            millimetre between checks).
        refine: when no candidate is left, lay out the prior's sites again, one level
            denser (:func:`~explorer.strategies.layouts.refined_layout`), up to this
            many times; a new site within ``lane_spacing / 2`` of an earlier one is
            left out.

    Transfers run at ``max_velocity`` 1 rad/s and ``max_acceleration`` 4 rad/s^2 (the
    executor's defaults are the context's 0.3 and 2; the Panda allows 2.175-2.61 rad/s and
    7.5-20 rad/s^2; guarded approaches and strokes keep their own, slower speeds). Against
    0.3 rad/s they raised ``coverage_5mm`` on each of 16 shapes measured (10 tuning, 6 test;
    ``notebooks/results/issue15/speed/``). They became the default once the two ways they
    had hurt a finger on ``gen:extrusion:100`` were closed: a retreat that dragged a caught
    finger onto its stop (such a finger is now released) and the way back of an approach
    that had wedged the finger unsensed (it now retraces its line slowly)
    (``notebooks/results/issue15/status-fe536bb/``, ``status-8e879be/``). ``--option
    max_velocity=0.3 --option max_acceleration=2.0`` gives the slower transfers back.

    ``planned`` strokes by default: ``stroke`` 0.12 m, ``blend`` and ``stroke_follow``
    100 rad/m (:class:`~explorer.strategies.probe_options.ProbeOptions`; ``stroke=0``
    gives the guarded pokes of ``scripted``). Measured with the transfers at 0.3 rad/s on
    15 tuning shapes (the five shipped ones, ``gen:FAMILY:0-1``), seed 0, no noise: median
    ``coverage_5mm`` 0.106 in 60 s and 0.465 in 300 s (where the prior, ``refine``, is laid
    out again denser once its sites are used up), 0 rigid collisions; with the transfers at
    1 rad/s the default box gave 0.287 in 60 s (0.183) and 0.651 in 300 s (0.617), and
    0.266 in 60 s at ``8e879be``. In 300 s one of the 15 maps was
    unsound
    (``gen:extrusion:0``: the simulated finger slipped into the concave triangle mesh
    unsensed; concave meshes now collide as solid pieces, and that map is sound).

    With strokes (``stroke``), a probe that touched is followed by its lanes, the
    probe shifted ``lane_spacing`` [m] across the stroke to either side
    (:mod:`explorer.strategies.lanes`; with ``raster``, the executor runs one side's
    lanes itself and only the other side's are proposed), before any other
    candidate; the rolled and shifted variants are not run.
    """

    cost: str = DEFAULT_COST
    planner: str = "rrtstar"
    # planned strokes by default (the executor's options, ProbeOptions, default to pokes)
    stroke: float = 0.12
    blend: bool = True
    stroke_follow: float = 100.0
    # transfers at 1 rad/s and 4 rad/s^2 (the executor's defaults: the context's 0.3, and 2)
    max_velocity: float | None = 1.0
    max_acceleration: float = 4.0
    plan_time: float = 3.0
    plan_checks: int = 15
    candidates: int = 6
    screen: int = 40
    forbidden: float = 100.0
    follow_step: float = 0.014
    follow_limit: int = 24
    follow_inset: float = 0.004
    max_attempts: int = 5
    idle_ticks: int = 240
    cost_resolution: float = 0.05
    transfer_check_step: float = 0.001
    refine: int = 3

    def validate(self) -> None:  # noqa: D102
        super().validate()
        self.require_positive("plan_time", "plan_checks", "candidates", "screen", "forbidden",
                              "follow_step", "follow_limit", "max_attempts", "cost_resolution",
                              "transfer_check_step")
        self.require_at_least(0.0, "follow_inset", "idle_ticks", "refine")
        PlannerOptions(planner=self.planner, time_budget=self.plan_time)  # a bad name fails here
