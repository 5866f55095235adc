"""The options of :class:`explorer.sweeping.sweeper.Sweeper` (margins, thresholds, rules)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from explorer.exceptions import InvalidInputError
from explorer.sweeping.contact_model import FrictionCone


@dataclass(frozen=True)
class SweeperOptions:
    """Options of :class:`Sweeper`.

    Attributes:
        margin: safety margin [m]: links are shrunk by it before voxels are
            emptied and grown by it when contact candidates are collected. It
            must cover the error of the measured link poses (sensor noise) and
            how far the simulator lets links penetrate objects.
        span_threshold: a set whose largest voxel-centre distance is at most this
            [m] is a localized contact (the paper used 40 mm with 1 mm voxels).
        reopen_distance: while contact persists, open a new set each time some
            corner of the sensing link's bounds has moved this far [m] since the
            last set opened; ``None`` opens sets only at contact onset.
        contact_model: when given, and the update carries a
            :class:`~explorer.sweeping.contact_model.TorqueReading`, a new set keeps only
            the candidates where a single contact within the friction cone could
            have bent the joint the measured way, and (when the reading carries
            an earlier pose) moved the way the finger did (paper Fig. 6).
            ``None``: every candidate, as in Algorithm 1.
        tip_margin: extra margin [m] at the tip (the +z end of a sensing box
            link) while no contact is detected: a force whose line passes near
            the compliant joint (the tip pushed along the finger, or an edge
            meeting a tip edge) barely bends it, and the link may be sinking
            into an object unseen; the tip's last ``tip_margin`` then empties
            nothing. In a detected contact the joint is bent, the force has a
            lever and the link does not sink, so the whole link (shrunk by
            ``margin``) empties as usual.
        edge_radius: the box links' edges and corners are rounded by this [m]
            (:attr:`robots.finger.FingerSpec.edge_radius`): voxels are emptied
            only inside the rounded links (:meth:`Sweeper._emptying`), and contact
            candidates are collected as for the sharp box shrunk by
            :attr:`explorer.map.link_voxels.LinkVoxelizer.inside_margin`.
        thickness_threshold: when given, a set localizes only when, besides its
            span, its extent along its surface normal estimate (the finger's normal
            there, reversed: :meth:`Sweeper._normal`) is at most this [m] more than
            a flat contact leaves (:func:`~.contact_sets.sheet_within`): a sheet or a
            line on the surface, not a set that still holds voxels off the surface
            beside the finger (a 40 mm span admits those: they put Contact voxels
            15-30 mm off the object). A set whose normal cannot be estimated does
            not localize. None: the span alone (the paper).
        contact_radius: when given, the radius rule replaces the span rule (and the
            thickness one): a set localizes once one of its voxels lies within this
            [m] of every other one of its voxels, and only such voxels become
            Contact. Since the set keeps a voxel that holds the contact, every
            Contact voxel is then within this of one, whatever the object's shape:
            a sheet or a line the pad left over an edge, whose voxels a span rule
            would all call Contact though the object may be under few of them,
            stays PossibleContact (an outer bound). A localized set that narrows on
            paints the voxels that come within the radius. None: the span rule.
    """

    margin: float = 0.0005
    span_threshold: float = 0.040
    reopen_distance: float | None = 0.002
    contact_model: FrictionCone | None = None
    tip_margin: float = 0.0
    edge_radius: float = 0.0
    thickness_threshold: float | None = None
    contact_radius: float | None = None

    def __post_init__(self) -> None:
        for name in ("thickness_threshold", "contact_radius"):
            t = getattr(self, name)
            if t is not None and not (isinstance(t, int | float) and np.isfinite(t) and t >= 0):
                raise InvalidInputError(
                    f"SweeperOptions.{name} must be a length >= 0 [m] or None, got {t!r}"
                )
        for name in ("margin", "span_threshold", "tip_margin", "edge_radius"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not np.isfinite(v) or v < 0:
                raise InvalidInputError(
                    f"SweeperOptions.{name} must be a length >= 0 [m], got {v!r}"
                )
        r = self.reopen_distance
        if r is not None and (not np.isfinite(r) or r <= 0):
            raise InvalidInputError(
                f"SweeperOptions.reopen_distance must be > 0 [m] or None, got {r!r}"
            )
