"""``explorer run``: one episode from command-line flags to files.

Everything is checked before anything is written; the files (``episode.json``,
``map.npz``, ``map.png``) are written only after the episode, each atomically,
so a bad flag or an interrupted run leaves no half-written file.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable
from pathlib import Path

from explorer.cli.interrupts import interrupts_raise
from explorer.evaluation.episodes import (
    HEADLINE_METRICS,
    EpisodeResult,
    run_episode,
    write_outputs,
)
from explorer.io.safe_write import check_folder, staged
from explorer.runtime.config import EpisodeConfig

#: The files ``explorer run`` writes into its folder.
OUTPUT_FILES = ("episode.json", "map.npz", "map.png", "object.obj", "trajectory.npz")


def default_out_dir(cfg: EpisodeConfig) -> Path:
    """``runs/<object>-<strategy>-seed<N>`` under the current directory."""
    obj = cfg.object.get("kind", "object")
    if obj in ("mesh", "urdf"):
        obj = Path(str(cfg.object.get("path", obj))).stem
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{obj}-{cfg.strategy}-seed{cfg.seed}")
    return Path("runs") / name


SUMMARY_KEYS = (*HEADLINE_METRICS, "real_time_factor")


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
            "probes and lines laid out so far started); give it a longer --budget"
        )
    idle = (result.strategy.get("time_by_motion") or {}).get("idle")
    sim = result.metrics.get("sim_time_s") or 0.0
    if idle is not None and sim > 0 and idle >= 0.9 * sim \
            and not result.metrics.get("contacts_detected"):
        no_candidate = (result.strategy.get("stats") or {}).get("no_candidate")
        lines.append(
            f"note: the {result.strategy.get('name')} strategy stood idle {idle:.0f} of "
            f"{sim:.0f} s and touched nothing: no probe it laid out could start"
            + (f" ({no_candidate} decisions found none)" if no_candidate is not None else "")
            + "; options that turn or tilt the finger can put every probe's start where the "
            "arm may not go (--option psi needs a longer --option standoff, e.g. 0.025)"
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
    """Run ``cfg`` with a progress bar, write the files; returns (result, files).

    The output folder is checked first (a folder we can write, no symlink or device where
    a file goes); the files are committed together once all are written, so an
    interrupt (SIGINT, SIGTERM) or a failure leaves the folder as it was.
    """
    folder = out or default_out_dir(cfg)
    check_folder(folder, OUTPUT_FILES)
    update, close = progress_bar(cfg.budget) if not quiet else (None, lambda: None)
    with interrupts_raise() as check:

        def progress(t: float) -> None:
            check()
            if update is not None:
                update(t)

        try:
            # the per-tick trace is kept for trajectory.npz (explorer replay reads it)
            result = run_episode(cfg, progress=progress, record=True)
        finally:
            close()
        with staged(folder):
            files = write_outputs(result, folder)
            check()
    if cfg.record is not None:
        files["recording"] = Path(cfg.record)
    return result, files
