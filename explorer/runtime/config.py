"""What defines an episode: :class:`EpisodeConfig`, and the command line's forms of it.

``explorer run``'s flags (``--object box:0.06,0.04,0.08``, ``--friction-cone none``,
...) are parsed here into DESIGN.md's object spec and an :class:`EpisodeConfig`,
so that the command line, ``explorer batch`` grids and ``explorer compare`` read
them the same way.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from explorer.exceptions import InvalidInputError
from explorer.runtime.prior import PRIOR_MARGIN_RANGE, check_box, check_margin_range
from sim.world_options import OBJECT_SKIN

#: Default dimensions [m] of the primitives when ``--object`` names only the kind.
DEFAULT_DIMENSIONS = {"box": [0.06, 0.04, 0.08], "cylinder": [0.025, 0.08], "sphere": [0.03]}
NAMED_OBJECTS = ("l_block", "u_channel")
#: How ``--object`` names a generated object: ``gen:FAMILY:SEED`` (``gen:test`` in lists).
GENERATED_PREFIX = "gen:"


def _numbers(text: str, count: int, what: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError as exc:
        raise InvalidInputError(f"{what} needs {count} numbers in [m], got {text!r}") from exc
    if len(values) != count or not all(math.isfinite(v) and v > 0 for v in values):
        raise InvalidInputError(f"{what} needs {count} positive numbers in [m], got {text!r}")
    return values


def parse_object(
    text: str,
    position: Sequence[float] | None = None,
    yaw: float | None = None,
    scale: float = 1.0,
) -> dict[str, Any]:
    """Object spec (DESIGN.md's form) from ``--object``, ``--position``, ``--yaw``, ``--scale``.

    ``gen:FAMILY:SEED`` names a generated object (:mod:`sim.generated`); it stands where
    its generator places it unless ``position`` or ``yaw`` is given. Other objects stand
    at (0.5, 0) with yaw 0 unless given. None means "not given".

    Raises:
        InvalidInputError: an unknown kind or family, bad dimensions, seed, position, yaw
            or scale.
    """
    if not (math.isfinite(scale) and scale > 0):
        raise InvalidInputError(f"--scale must be a positive number, got {scale!r}")
    if yaw is not None and not math.isfinite(yaw):
        raise InvalidInputError(f"--yaw must be a finite angle [rad], got {yaw!r}")
    pos = [0.5, 0.0] if position is None else [float(v) for v in position]
    if len(pos) not in (2, 3) or not all(math.isfinite(v) for v in pos):
        raise InvalidInputError(f"--position takes X Y [Z] in [m], got {position!r}")
    spec: dict[str, Any]
    lower = text.lower()
    if text.startswith(GENERATED_PREFIX):
        spec = parse_generated(text)
        pos = spec["position"][:2] if position is None else pos  # lifted onto the table
        yaw = spec["yaw"] if yaw is None else yaw
    elif lower.endswith((".obj", ".stl")):
        spec = {"kind": "mesh", "path": str(Path(text).expanduser())}
    elif lower.endswith(".urdf"):
        spec = {"kind": "urdf", "path": str(Path(text).expanduser())}
    else:
        kind, _, dims = text.partition(":")
        if kind in DEFAULT_DIMENSIONS:
            n = len(DEFAULT_DIMENSIONS[kind])
            values = _numbers(dims, n, kind) if dims else list(DEFAULT_DIMENSIONS[kind])
            keys = {"box": ["size"], "cylinder": ["radius", "height"], "sphere": ["radius"]}[kind]
            spec = {"kind": kind}
            if kind == "box":
                spec["size"] = values
            else:
                spec.update(dict(zip(keys, values, strict=True)))
        elif kind in NAMED_OBJECTS and not dims:
            spec = {"kind": kind}
        else:
            raise InvalidInputError(
                f"unknown object {text!r}; use box[:sx,sy,sz], cylinder[:r,h], sphere[:r], "
                f"{', '.join(NAMED_OBJECTS)}, gen:FAMILY:SEED, or a .obj/.stl/.urdf file"
            )
    if spec["kind"] in ("mesh", "urdf") and not Path(spec["path"]).is_file():
        raise InvalidInputError(f"object file {spec['path']} does not exist")
    spec.update({"position": pos, "yaw": 0.0 if yaw is None else float(yaw),
                 "scale": float(scale)})  # fmt: skip
    return spec


def parse_generated(text: str) -> dict[str, Any]:
    """The spec of ``gen:FAMILY:SEED`` as its generator places it (kind ``generated``).

    Raises:
        InvalidInputError: not that form, an unknown family (the message lists them), or a
            seed that is not an integer >= 0.
    """
    from sim.generated import FAMILIES, generate

    parts = text.split(":")
    if len(parts) != 3 or not parts[0] == "gen":
        raise InvalidInputError(f"generated objects are gen:FAMILY:SEED, got {text!r}")
    family, seed_text = parts[1], parts[2]
    if family not in FAMILIES:
        raise InvalidInputError(
            f"unknown generated family {family!r} in {text!r}; families: {', '.join(FAMILIES)}"
        )
    if not seed_text.isdigit():
        raise InvalidInputError(f"seed of {text!r} must be an integer >= 0, got {seed_text!r}")
    return generate(family, int(seed_text)).spec()


def expand_objects(texts: Sequence[str]) -> list[str]:
    """``--objects`` items with ``gen:test`` expanded to the fixed test set (family-major)."""
    from sim.generated import TEST_SET

    out: list[str] = []
    for t in texts:
        out.extend(f"gen:{f}:{s}" for f, s in TEST_SET) if t == "gen:test" else out.append(t)
    return out


@dataclass(frozen=True)
class EpisodeConfig:
    """Everything that defines an episode (written to ``episode.json``).

    Attributes:
        object: the object spec in DESIGN.md's form (``kind``, dimensions,
            ``position``, ``yaw``, ``scale``, ``path``).
        strategy: registered strategy name or ``module:Class``.
        strategy_options: keyword options for the strategy.
        budget: simulated time [s] of the episode.
        resolution: voxel edge [m].
        seed: seed of everything random (noise, strategy).
        noise: sensor noise preset name (``none``, ``paper``, ``paper15``).
        target_prior: the range ``(low, high)`` [m] from which each side of the
            object's bounding box is grown, independently and seeded, to make the
            target volume when none is given (the stand-in for the vision system;
            :mod:`explorer.runtime.prior`), cut at the table top.
        target: explicit target volume ``[[x0, y0, z0], [x1, y1, z1]]`` [m], or None;
            it must hold the whole object, unless ``target_slice``.
        target_slice: the explicit target is a slice through the object, not a box
            that holds it (the planar reproduction's one-voxel layer, whose strategy
            is guided by the known outline): it is not checked to hold the object.
        margin: sweeper safety margin [m]; None derives it from the noise bound
            and the simulator's penetration bound.
        span_threshold: contact-set extent classified as localized [m].
        contact_thickness: a set localizes only when, besides its span, its extent
            along its normal estimate is at most this many voxels beyond what a flat
            contact leaves (two margins, and a tilted face's staircase: a sheet or
            line on the surface; ``SweeperOptions.thickness_threshold`` in
            :mod:`explorer.sweeping.sweeper`); None: the span alone, as the paper.
            Used only when ``contact_radius`` is None.
        contact_radius: the radius rule [voxels]: a set localizes once one of its
            voxels lies within this many voxels of every other one, and only such
            voxels become Contact (``SweeperOptions.contact_radius``): each Contact
            voxel is then within this of the voxel that holds the contact, so the
            contact error is at most this plus 0.37 voxel, on any object. A pad's
            sheet or line stays PossibleContact. None: the span rule
            (``span_threshold`` and ``contact_thickness``), as the paper.
        tip_margin: extra sweeper margin [m] at the distal link's tip while no
            contact is detected (:class:`explorer.sweeping.sweeper.SweeperOptions`), against
            the unsensed sinking of a force through the compliant joint; None:
            what :data:`BLIND_SINKING_BOUND` needs beyond ``margin``, so that no
            emptied voxel's *cube* reaches into where the tip may have sunk (0.3 mm
            without noise, none under ``paper`` noise, whose margin is larger).
        contact_threshold_deg: deflection that means contact [deg].
        stall_lag: the second contact channel: a fingertip lagging its commanded
            position by this much [m] (from the arm's measured angles, the finger
            straight) means contact (:class:`explorer.sweeping.detector.StallDetector`;
            a push along the finger the joint cannot see stalls the arm); None: the
            joint's deflection alone, as the paper.
        friction_cone: largest finger-object friction coefficient assumed by the
            single-contact tests that narrow each new contact set by the direction
            the joint bends and by how the finger moved while the contact held
            (:mod:`explorer.sweeping.contact_model`); None opens sets with every candidate,
            as the paper's Algorithm 1.
        object_skin: how far [m] the simulated object's collision surface lies
            outside its true solid (:data:`sim.world_options.OBJECT_SKIN`: it takes the
            solver's sinking, and moves contacts that far out).
        record: a ``.rrd`` file to write a Rerun recording of the episode to
            (:mod:`explorer.io.recording`; needs the ``viz`` extra), or None.
        record_rate: how often [Hz, simulated time] the recording logs the link poses
            and the map's changes (the deflection and the contact flag go every tick).
    """

    object: Mapping[str, Any] = field(
        default_factory=lambda: {"kind": "box", "size": [0.06, 0.04, 0.08]}
    )
    strategy: str = "scripted"
    strategy_options: Mapping[str, Any] = field(default_factory=dict)
    budget: float = 60.0
    resolution: float = 0.001
    seed: int = 0
    noise: str = "none"
    target_prior: tuple[float, float] = PRIOR_MARGIN_RANGE
    target: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    target_slice: bool = False
    margin: float | None = None
    span_threshold: float = 0.040
    contact_thickness: float | None = 2.0
    contact_radius: float | None = 1.5
    tip_margin: float | None = None
    contact_threshold_deg: float = 15.0
    stall_lag: float | None = 0.003
    friction_cone: float | None = 1.0
    object_skin: float = OBJECT_SKIN
    record: str | None = None
    record_rate: float = 10.0

    def __post_init__(self) -> None:
        if self.record is not None and not (
                isinstance(self.record, str) and self.record.endswith(".rrd")):
            raise InvalidInputError(f"record must be a .rrd file name or None, got {self.record!r}")
        rate = self.record_rate
        if not (isinstance(rate, int | float) and math.isfinite(rate) and 0 < rate <= 1000):
            raise InvalidInputError(f"record_rate must be in (0, 1000] Hz, got {rate!r}")
        skin = self.object_skin
        if not (isinstance(skin, int | float) and math.isfinite(skin) and 0 <= skin <= 0.005):
            raise InvalidInputError(f"object_skin must be a length in [0, 5 mm] [m], got {skin!r}")
        f = self.friction_cone
        if f is not None and not (isinstance(f, int | float) and np.isfinite(f) and f >= 0):
            raise InvalidInputError(
                f"friction_cone must be a friction coefficient >= 0 or None, got {f!r}"
            )
        if not (np.isfinite(self.budget) and self.budget > 0):
            raise InvalidInputError(
                f"budget must be a positive number of seconds, got {self.budget!r}"
            )
        if not (np.isfinite(self.resolution) and self.resolution > 0):
            raise InvalidInputError(
                f"resolution must be a positive length [m], got {self.resolution!r}"
            )
        for name in ("contact_thickness", "contact_radius"):
            ct = getattr(self, name)
            if ct is not None and not (
                    isinstance(ct, int | float) and math.isfinite(ct) and ct >= 0):
                raise InvalidInputError(
                    f"{name} must be a number of voxels >= 0 or None, got {ct!r}")
        lag = self.stall_lag
        if lag is not None and not (
            isinstance(lag, int | float) and np.isfinite(lag) and lag > 0
        ):
            raise InvalidInputError(f"stall_lag must be a length > 0 [m] or None, got {lag!r}")
        object.__setattr__(self, "target_prior", check_margin_range(self.target_prior))
        if self.target is not None:
            if len(self.target) != 2:
                raise InvalidInputError(
                    f"target must be [[x0, y0, z0], [x1, y1, z1]] [m], got {self.target!r}"
                )
            lo, hi = check_box(*self.target, what="target")
            object.__setattr__(self, "target", (tuple(lo.tolist()), tuple(hi.tolist())))
        if self.resolution < 0.0002:
            raise InvalidInputError(f"resolution {self.resolution} m is finer than 0.2 mm")

    def to_json(self) -> dict[str, Any]:
        """JSON-ready form."""
        d = asdict(self)
        d["object"] = dict(self.object)
        d["strategy_options"] = dict(self.strategy_options)
        d["target_prior"] = list(self.target_prior)
        if self.target is not None:
            d["target"] = [list(v) for v in self.target]
        return d


def episode_config(
    obj: dict[str, Any],
    strategy: str,
    cost: str | None,
    budget: float,
    resolution: float,
    seed: int,
    noise: str,
    friction_cone: float | None = EpisodeConfig.friction_cone,
    target: Sequence[float] | None = None,
) -> EpisodeConfig:
    """The episode of a parsed object spec; a cost (if any) goes to the strategy.

    ``target``: ``--target``'s six numbers ``X0 Y0 Z0 X1 Y1 Z1`` [m], or None (the
    camera prior draws one).
    """
    box = None
    if target is not None:
        if len(target) != 6:
            raise InvalidInputError(f"--target takes X0 Y0 Z0 X1 Y1 Z1 in [m], got {target!r}")
        box = (tuple(float(v) for v in target[:3]), tuple(float(v) for v in target[3:]))
    return EpisodeConfig(
        object=obj,
        strategy=strategy,
        strategy_options={"cost": cost} if cost else {},
        budget=budget,
        resolution=resolution,
        seed=seed,
        noise=noise,
        friction_cone=friction_cone,
        target=box,
    )


def _number_or_none(text: str, flag: str, what: str) -> float | None:
    """A flag's value: a finite number >= 0, or ``none``; else a one-line refusal."""
    if text.strip().lower() == "none":
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0):
        raise InvalidInputError(f"{flag} takes {what} >= 0 or 'none', got {text!r}")
    return value


def parse_friction(text: str) -> float | None:
    """``--friction-cone``: a friction coefficient >= 0, or ``none`` (Algorithm 1 as published).

    Raises:
        InvalidInputError: neither.
    """
    return _number_or_none(text, "--friction-cone", "a friction coefficient")


def parse_contact_radius(text: str) -> float | None:
    """``--contact-radius``: a number of voxels >= 0, or ``none`` (the paper's span rule).

    Raises:
        InvalidInputError: neither.
    """
    return _number_or_none(text, "--contact-radius", "a number of voxels")


def parse_options(items: Sequence[str]) -> dict[str, Any]:
    """``--option KEY=VALUE`` items as strategy options; VALUE is JSON, or else a string.

    Raises:
        InvalidInputError: an item without ``=`` or without a key, or a key given twice.
    """
    import json

    out: dict[str, Any] = {}
    for item in items:
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq or not key.isidentifier():
            raise InvalidInputError(f"--option takes KEY=VALUE with KEY a name, got {item!r}")
        if key in out:
            raise InvalidInputError(f"--option {key} is given twice")
        try:
            out[key] = json.loads(text)
        except json.JSONDecodeError:
            out[key] = text
    return out
