"""``scripted``: the paper's hand-driven protocol (section IV) as a fixed script, in 3D.

The object is known only through the target volume (a box that holds it, as a
camera gives it): the strategy lays out **sites** on that box, points on its top
face and on its four sides, each with an approach direction along the face's
inward normal (:mod:`explorer.strategies.layouts`). At each site it runs a few
**probes** (:mod:`explorer.strategies.probes`), guarded straight-line approaches
of the fingertip, each in a slightly different finger pose:

- the first with the finger tilted by ``tilt`` so that the distal link's tip
  leads (fingertip tracing, Fig. 3d: an edge of the tip touches first);
- then rolled by ``+-roll`` about the axis perpendicular to the finger and the
  face normal (the paper's rolling), and shifted by ``+-side`` [m] along that
  axis (the paper's side-to-side sweep, which empties the voxels beside the
  finger's side faces);
- after a side site's probes, clearing lines down beside the surface they met.

A probe stops on the detector's contact flag, backs off, sweeps the faces that
met the surface and returns to its start outside the target volume. A site
where the first probe touches nothing is left at once. Between sites the finger
is lifted above the target volume, carried across and lowered, all on straight
Cartesian lines solved by IK on closely spaced waypoints; the rigid bodies keep
``clearance`` outside the target volume or stay in voxels the map has emptied,
so only the compliant distal link ever enters unexplored space.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from explorer.runtime.strategy import Strategy, StrategyContext, Tick
from explorer.strategies.layouts import (
    FaceLayoutOptions,
    ProbeSequence,
    face_line,
    face_sites,
    probe_variants,
    start_probes,
)
from explorer.strategies.probe_options import ProbeOptions
from explorer.sweeping.sweeper import Sweeper
from sim.control import JointPath, JointSetpoint
from sim.observation import Observation


@dataclass(frozen=True)
class ScriptedOptions(ProbeOptions, FaceLayoutOptions):
    """Options of ``scripted``: how probes move and where the sites go.

    See :class:`~explorer.strategies.probe_options.ProbeOptions` and
    :class:`~explorer.strategies.layouts.FaceLayoutOptions` for each field.
    """

    def validate(self) -> None:  # noqa: D102
        ProbeOptions.validate(self)
        FaceLayoutOptions.validate(self)


class ScriptedStrategy(Strategy[ScriptedOptions]):
    """Approach, roll and sweep at sites laid out on the target volume (paper section IV).

    Options: :class:`ScriptedOptions` (keywords or an instance).
    """

    name: ClassVar[str] = "scripted"
    options_class = ScriptedOptions

    def reset(self, ctx: StrategyContext, obs: Observation) -> None:  # noqa: D102
        o = self.options
        self.probes = start_probes(ctx, obs, o)
        self.sequence = ProbeSequence(
            face_sites(self.probes.lo, self.probes.hi, o), probe_variants(o.roll, o.side),
            lambda site, surface: [face_line(site, offset, ctx, o, surface)
                                   for offset in o.face_lines],
            deepen=o.deepen,
        )

    def next_command(self, tick: Tick, sweeper: Sweeper) -> JointPath | JointSetpoint | None:  # noqa: D102
        return self.probes.next_command(tick, lambda: self.sequence.next_probe(self.probes),
                                        sweeper)

    def describe(self) -> dict[str, object]:
        """Options, and how often the finger caught and was followed (``complies``).

        ``stalls``: how often a guarded move stopped on the arm's tracking error.
        """
        d = super().describe()
        if hasattr(self, "probes"):
            d.update(self.probes.counts())
        return d
