"""Lanes: strokes laid side by side, so that a face once touched is stroked all over.

After a probe whose approach touched (and so stroked: ``ProbeOptions.stroke``),
:class:`Lanes` proposes the same probe shifted ``spacing`` to either side, across
the stroke (along the face, perpendicular to the stroke's direction); each lane that
touches proposes the next one on its side, and a lane that touches nothing ends its
side. So the lanes spread over the object's face as far as the face goes, whatever
the object's size, from nothing but the contacts (the target volume bounds them).

A top site's lane keeps its site's lean (the direction the tip leans to, so every
stroke of the lanes runs the same way); a side site's lane is the site moved along
the face.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from explorer.strategies.sites import Z_AXIS, Site


def lean_of(site: Site, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.float64]:
    """The horizontal unit direction a top site's tip leans to (as the executor sets it)."""
    h = site.p - 0.5 * (lo + hi) if site.lean is None else site.lean.copy()
    h[2] = 0.0
    n = float(np.linalg.norm(h))
    return h / n if n > 1e-6 else np.array([-1.0, 0.0, 0.0])


def across(site: Site, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit direction [-] from a site to its neighbouring lanes (along the face, across strokes)."""
    if site.top:
        return np.cross(lean_of(site, lo, hi), Z_AXIS)
    e = np.cross(site.d, Z_AXIS)
    n = float(np.linalg.norm(e))
    return e / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])


def inside_face(p: NDArray[np.float64], site: Site, lo: NDArray[np.float64],
                hi: NDArray[np.float64], inset: float) -> bool:
    """Whether ``p`` [m] lies ``inset`` [m] inside the target volume's face of ``site``."""
    axes = [0, 1] if site.top else [int(np.argmax(np.abs(np.cross(site.d, Z_AXIS))))]
    return all(lo[a] + inset <= p[a] <= hi[a] - inset for a in axes)


class Lanes:
    """Lane sites waiting to be probed, and the rule that makes them (see the module doc).

    Args:
        lo, hi: corners [m] of the target volume.
        spacing: distance [m] between neighbouring lanes.
        inset: lanes stay this far [m] inside the target volume's face.
    """

    def __init__(self, lo: NDArray[np.float64], hi: NDArray[np.float64], spacing: float,
                 inset: float) -> None:
        self.lo, self.hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
        self.spacing, self.inset = float(spacing), float(inset)
        self.pending: list[tuple[Site, float]] = []  # (site, side: +1, -1 or 0 for both)
        self._done: list[NDArray[np.float64]] = []  # sites already laid out

    def touched(self, site: Site, side: float = 0.0) -> None:
        """``site``'s probe touched: lay out its neighbour(s) (both sides for ``side`` 0)."""
        e = across(site, self.lo, self.hi)
        lean = lean_of(site, self.lo, self.hi) if site.top else None
        self._done.append(site.p)
        for sign in ((1.0, -1.0) if side == 0.0 else (side,)):
            p = site.p + sign * self.spacing * e
            if not self._inside(p, site) or self._seen(p):
                continue
            self._done.append(p)
            self.pending.append((Site(p, site.d, site.top, None, lean), sign))

    def take(self, site: Site) -> float | None:
        """Remove ``site`` from the pending lanes; its side, or None if it was not one."""
        for i, (s, sign) in enumerate(self.pending):
            if s is site:
                del self.pending[i]
                return sign
        return None

    def _inside(self, p: NDArray[np.float64], site: Site) -> bool:
        return inside_face(p, site, self.lo, self.hi, self.inset)

    def _seen(self, p: NDArray[np.float64]) -> bool:
        return any(float(np.linalg.norm(p - q)) < 0.5 * self.spacing for q in self._done)
