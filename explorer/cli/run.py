"""``explorer run``: one episode from command-line flags to files.

Everything is checked before anything is written; the files (``episode.json``,
``map.npz``, ``map.png``) are written only after the episode, each atomically,
so a bad flag or an interrupted run leaves no half-written file.
"""

from __future__ import annotations

import json
import math
import re
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from explorer.exceptions import InvalidInputError
from explorer.io.figures import plot_map
from explorer.io.map_io import atomic_write, save_map
from explorer.runtime.episode import EpisodeConfig, EpisodeResult, run_episode

#: Default dimensions [m] of the primitives when ``--object`` names only the kind.
DEFAULT_DIMENSIONS = {"box": [0.06, 0.04, 0.08], "cylinder": [0.025, 0.08], "sphere": [0.03]}
NAMED_OBJECTS = ("l_block", "u_channel")
NOISE_PRESETS = ("none", "paper", "paper15")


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
    yaw: float = 0.0,
    scale: float = 1.0,
) -> dict[str, Any]:
    """Object spec (DESIGN.md's form) from ``--object``, ``--position``, ``--yaw``, ``--scale``.

    Raises:
        InvalidInputError: an unknown kind, bad dimensions, position, yaw or scale.
    """
    if not (math.isfinite(scale) and scale > 0):
        raise InvalidInputError(f"--scale must be a positive number, got {scale!r}")
    if not math.isfinite(yaw):
        raise InvalidInputError(f"--yaw must be a finite angle [rad], got {yaw!r}")
    pos = [0.5, 0.0] if position is None else [float(v) for v in position]
    if len(pos) not in (2, 3) or not all(math.isfinite(v) for v in pos):
        raise InvalidInputError(f"--position takes X Y [Z] in [m], got {position!r}")
    spec: dict[str, Any]
    lower = text.lower()
    if lower.endswith((".obj", ".stl")):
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
                f"{', '.join(NAMED_OBJECTS)}, or a .obj/.stl/.urdf file"
            )
    if spec["kind"] in ("mesh", "urdf") and not Path(spec["path"]).is_file():
        raise InvalidInputError(f"object file {spec['path']} does not exist")
    spec.update({"position": pos, "yaw": float(yaw), "scale": float(scale)})
    return spec


def default_out_dir(cfg: EpisodeConfig) -> Path:
    """``runs/<object>-<strategy>-seed<N>`` under the current directory."""
    obj = cfg.object.get("kind", "object")
    if obj in ("mesh", "urdf"):
        obj = Path(str(cfg.object.get("path", obj))).stem
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{obj}-{cfg.strategy}-seed{cfg.seed}")
    return Path("runs") / name


def episode_config(
    obj: dict[str, Any],
    strategy: str,
    cost: str | None,
    budget: float,
    resolution: float,
    seed: int,
    noise: str,
    friction_cone: float | None = EpisodeConfig.friction_cone,
) -> EpisodeConfig:
    """The episode of a parsed object spec; a cost (if any) goes to the strategy."""
    return EpisodeConfig(
        object=obj,
        strategy=strategy,
        strategy_options={"cost": cost} if cost else {},
        budget=budget,
        resolution=resolution,
        seed=seed,
        noise=noise,
        friction_cone=friction_cone,
    )


def parse_friction(text: str) -> float | None:
    """``--friction-cone``: a friction coefficient >= 0, or ``none`` (Algorithm 1 as published).

    Raises:
        InvalidInputError: neither.
    """
    if text.strip().lower() == "none":
        return None
    try:
        mu = float(text)
    except ValueError:
        mu = math.nan
    if not (math.isfinite(mu) and mu >= 0):
        raise InvalidInputError(
            f"--friction-cone takes a friction coefficient >= 0 or 'none', got {text!r}"
        )
    return mu


def write_outputs(result: EpisodeResult, out: Path, figure: bool = True) -> dict[str, Path]:
    """Write ``map.npz``, ``map.png`` (unless not ``figure``) and, last, ``episode.json``."""
    out.mkdir(parents=True, exist_ok=True)
    files = {"map": save_map(out / "map.npz", result.map, result.sweeper.sets)}
    if figure:
        files["figure"] = plot_map(
            result.map, result.sweeper.sets, out / "map.png", title=_title(result)
        )
    text = json.dumps(result.episode_json(), indent=2, sort_keys=True) + "\n"
    atomic_write(out / "episode.json", lambda f: f.write(text.encode()))
    files["episode"] = out / "episode.json"
    return files


def _title(result: EpisodeResult) -> str:
    m = result.metrics
    err = m.get("contact_error_max_mm")
    err_s = "n/a" if err is None else f"{err:.2f} mm"
    return (
        f"{result.object_placement.get('kind')} - {result.config.strategy} - "
        f"{m['sim_time_s']:.0f} s: {m['contact_sets_localized']} localized contacts, "
        f"max error {err_s}"
    )


SUMMARY_KEYS = (
    "soundness_violations",
    "rigid_collisions",
    "finger_penetration_max_mm",
    "contacts_detected",
    "contact_sets_localized",
    "false_contacts",
    "contact_error_max_mm",
    "contact_error_mean_mm",
    "coverage",
    "free_coverage",
    "map_nodes",
    "map_bytes",
    "sim_time_s",
    "real_time_factor",
)


def summary(result: EpisodeResult, files: dict[str, Path]) -> str:
    """The short table ``explorer run`` prints on stdout."""
    w = max(len(k) for k in SUMMARY_KEYS) + 1
    lines = [f"{'metric':<{w}} value"]
    for k in SUMMARY_KEYS:
        v = result.metrics.get(k)
        s = "null" if v is None else (f"{v:.4g}" if isinstance(v, float) else str(v))
        lines.append(f"{k:<{w}} {s}")
    if result.strategy.get("complete") is False:
        lines.append(
            f"note: the budget ended the {result.strategy.get('name')} strategy's plan early "
            f"({result.strategy.get('probes_started')} of {result.strategy.get('probes_planned')} "
            "probes and lines started); give it a longer --budget"
        )
    pen = result.metrics.get("finger_penetration_max_mm")
    allowed = 1000.0 * (result.margin + result.tip_margin)
    if pen is not None and pen > allowed:
        lines.append(
            f"note: the finger sank up to {pen:.2f} mm into the object, deeper than the "
            f"sweeper's {allowed:.2f} mm margin at the tip (a contact force through the "
            "compliant joint barely bends it); Empty voxels near such contacts may be unsound"
        )
    lines.append(f"files: {', '.join(str(p) for p in files.values())}")
    return "\n".join(lines)


def progress_bar(total: float) -> tuple[Callable[[float], None], Callable[[], None]]:
    """A tqdm bar over simulated seconds on stderr: (update(t), close())."""
    from tqdm import tqdm

    bar = tqdm(
        total=round(total, 3),
        unit="sim s",
        file=sys.stderr,
        dynamic_ncols=True,
        bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]",
    )
    state = {"t": 0.0}

    def update(t: float) -> None:
        bar.update(round(t - state["t"], 3))
        state["t"] = t

    return update, bar.close


def run_and_write(cfg: EpisodeConfig, out: Path | None, quiet: bool = False) -> tuple:
    """Run ``cfg`` with a progress bar, write the files; returns (result, files)."""
    update, close = progress_bar(cfg.budget) if not quiet else (None, lambda: None)
    # Ctrl-C raises KeyboardInterrupt as usual, and is also remembered: code that
    # swallows the exception (a JIT compiling at that moment, say) cannot lose it,
    # because the loop's progress callback raises it again.
    interrupted: list[int] = []

    def on_sigint(signum: int, frame: object) -> None:
        interrupted.append(signum)
        raise KeyboardInterrupt

    def progress(t: float) -> None:
        if interrupted:
            raise KeyboardInterrupt
        if update is not None:
            update(t)

    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, on_sigint) if main else None
    try:
        result = run_episode(cfg, progress=progress)
    finally:
        close()
        if main:
            signal.signal(signal.SIGINT, previous)
    files = write_outputs(result, out or default_out_dir(cfg))
    return result, files
