"""Episodes end to end, and what is measured of them against the ground truth.

Metrics, the line-intersection baseline, the paper's reproduction, comparisons,
batches and benchmarks. May import every layer below it; not grasping.
"""

from typing import TYPE_CHECKING

from planners.plugins import lazy_exports

if TYPE_CHECKING:
    from explorer.evaluation.batch import load_grid, run_batch
    from explorer.evaluation.compare import compare
    from explorer.evaluation.episodes import EpisodeResult, run_episode, write_outputs
    from explorer.evaluation.metrics import map_metrics
    from explorer.evaluation.reproduce import reproduce_jentoft2011
    from explorer.evaluation.solids import Solid

__all__ = [
    "EpisodeResult",
    "Solid",
    "compare",
    "load_grid",
    "map_metrics",
    "reproduce_jentoft2011",
    "run_batch",
    "run_episode",
    "write_outputs",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "EpisodeResult": "explorer.evaluation.episodes:EpisodeResult",
    "Solid": "explorer.evaluation.solids:Solid",
    "compare": "explorer.evaluation.compare:compare",
    "load_grid": "explorer.evaluation.batch:load_grid",
    "map_metrics": "explorer.evaluation.metrics:map_metrics",
    "reproduce_jentoft2011": "explorer.evaluation.reproduce:reproduce_jentoft2011",
    "run_batch": "explorer.evaluation.batch:run_batch",
    "run_episode": "explorer.evaluation.episodes:run_episode",
    "write_outputs": "explorer.evaluation.episodes:write_outputs",
})
