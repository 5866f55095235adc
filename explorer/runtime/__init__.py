"""The closed loop of an episode, and the strategy interface it drives.

Its configuration, one control tick, the Gymnasium environment and the planners'
view of the map. May import :mod:`explorer.sweeping` and :mod:`explorer.map`; never a
strategy or the ground truth.
"""

from typing import TYPE_CHECKING

from planners.plugins import lazy_exports

if TYPE_CHECKING:
    from explorer.runtime.config import EpisodeConfig, episode_config, parse_friction, parse_object
    from explorer.runtime.episode import EpisodeRuntime, LoopResult, drive
    from explorer.runtime.gym_env import SpaceSweepingEnv
    from explorer.runtime.gym_env import register as register_env
    from explorer.runtime.options import Options
    from explorer.runtime.planning_view import SweeperMapView
    from explorer.runtime.strategy import DONE, Done, Strategy, StrategyContext, Tick

__all__ = [
    "DONE",
    "Done",
    "EpisodeConfig",
    "EpisodeRuntime",
    "LoopResult",
    "Options",
    "SpaceSweepingEnv",
    "Strategy",
    "StrategyContext",
    "SweeperMapView",
    "Tick",
    "drive",
    "episode_config",
    "parse_friction",
    "parse_object",
    "register_env",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "DONE": "explorer.runtime.strategy:DONE",
    "Done": "explorer.runtime.strategy:Done",
    "EpisodeConfig": "explorer.runtime.config:EpisodeConfig",
    "EpisodeRuntime": "explorer.runtime.episode:EpisodeRuntime",
    "LoopResult": "explorer.runtime.episode:LoopResult",
    "Options": "explorer.runtime.options:Options",
    "SpaceSweepingEnv": "explorer.runtime.gym_env:SpaceSweepingEnv",
    "Strategy": "explorer.runtime.strategy:Strategy",
    "StrategyContext": "explorer.runtime.strategy:StrategyContext",
    "SweeperMapView": "explorer.runtime.planning_view:SweeperMapView",
    "Tick": "explorer.runtime.strategy:Tick",
    "drive": "explorer.runtime.episode:drive",
    "episode_config": "explorer.runtime.config:episode_config",
    "parse_friction": "explorer.runtime.config:parse_friction",
    "parse_object": "explorer.runtime.config:parse_object",
    "register_env": "explorer.runtime.gym_env:register",
})
