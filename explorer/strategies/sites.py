"""The vocabulary of probes, shared by the executor and every site layout.

Where a probe touches (:class:`Site`), in which finger pose (:class:`Variant`), the
motions it is made of (:class:`Segment`), and the pose helpers they all use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Z_AXIS = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Site:
    """A point ``p`` [m] on the target volume (or a surface met) and the approach direction ``d``.

    With ``end`` set, the site is a **clearing line** instead: the finger held
    straight down, its tip run (guarded) from ``p`` to ``end`` [m] to sweep free
    space; ``d`` is then the line's direction.

    ``lean``: at a top site, the horizontal unit direction the tip leans to (default:
    away from the target volume's centre); a stroke goes the other way.
    """

    p: NDArray[np.float64]
    d: NDArray[np.float64]
    top: bool
    end: NDArray[np.float64] | None = None
    lean: NDArray[np.float64] | None = None


@dataclass(frozen=True)
class Variant:
    """A probe's finger pose at a site: extra tilt ``roll`` [rad], offset ``side`` [m].

    ``side`` is along the roll axis (perpendicular to the finger and the approach).
    """

    roll: float
    side: float


@dataclass
class Segment:
    """A commanded motion: waypoints (n, 7) [rad], speed [rad/s], stop on contact.

    ``kind`` is ``"approach"``, ``"clear"`` (a clearing line), ``"sweep"``, ``"ompl"`` (a
    planned transfer), a stroke's ``"settle"``, ``"lift"``, ``"return"``, ``"retrace"``,
    or ``""``.
    """

    waypoints: NDArray[np.float64]
    velocity: float
    guarded: bool
    kind: str = ""


def finger_rotation(a: NDArray[np.float64], e: NDArray[np.float64], psi: float) -> NDArray:
    """Rotation of the distal link: z along the finger axis ``a``, x from ``e`` turned by ``psi``.

    ``e`` is projected onto the plane normal to ``a``; ``psi`` [rad] turns the
    link about its own axis.
    """
    z = a / np.linalg.norm(a)
    x = e - (e @ z) * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    c, s = np.cos(psi), np.sin(psi)
    x, y = c * x + s * y, -s * x + c * y
    return np.column_stack([x, y, z])


def roll_axis(T: NDArray[np.float64], site: Site) -> NDArray[np.float64]:
    """Unit axis [-] perpendicular to the finger axis of pose ``T`` and the approach direction."""
    e = np.cross(T[:3, 2], site.d)
    n = float(np.linalg.norm(e))
    if n > 1e-9:
        return e / n
    f = np.cross(site.d, Z_AXIS)
    return f / max(float(np.linalg.norm(f)), 1e-9)


def shifted(T: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """``T`` translated by ``v`` [m]."""
    out = T.copy()
    out[:3, 3] += v
    return out
