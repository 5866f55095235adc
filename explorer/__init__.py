"""Space-Sweeping exploration by touch: the map, Algorithm 1, episodes, strategies, grasps.

Subpackages, lowest first (each imports only those before it): :mod:`.map`,
:mod:`.sweeping`, :mod:`.runtime`, :mod:`.strategies`, :mod:`.io`, then
:mod:`.evaluation` and :mod:`.grasping`, and :mod:`.cli` on top. The names below load on
first use, so ``import explorer`` stays light.
"""

from typing import TYPE_CHECKING

from planners.plugins import lazy_exports

if TYPE_CHECKING:
    from explorer.evaluation.episodes import EpisodeResult, run_episode, write_outputs
    from explorer.exceptions import (
        ExplorerError,
        InvalidInputError,
        MapFormatError,
        UnknownStrategyError,
    )
    from explorer.grasping.planning import plan_grasps
    from explorer.io.export import export_map
    from explorer.io.free_space import FreeSpace
    from explorer.io.map_io import load_map, save_map
    from explorer.map.voxel_map import Grid, State, VoxelMap
    from explorer.runtime.config import EpisodeConfig
    from explorer.runtime.episode import EpisodeRuntime
    from explorer.runtime.gym_env import SpaceSweepingEnv
    from explorer.runtime.gym_env import register as register_env
    from explorer.runtime.options import Options
    from explorer.runtime.strategy import DONE, Strategy, StrategyContext, Tick
    from explorer.strategies.check import check_strategy
    from explorer.strategies.registry import available_strategies, make_strategy
    from explorer.sweeping.contact_sets import SetStatus
    from explorer.sweeping.sweeper import Sweeper, SweeperOptions

__all__ = [
    "DONE",
    "EpisodeConfig",
    "EpisodeResult",
    "EpisodeRuntime",
    "ExplorerError",
    "FreeSpace",
    "Grid",
    "InvalidInputError",
    "MapFormatError",
    "Options",
    "SetStatus",
    "SpaceSweepingEnv",
    "State",
    "Strategy",
    "StrategyContext",
    "Sweeper",
    "SweeperOptions",
    "Tick",
    "UnknownStrategyError",
    "VoxelMap",
    "available_strategies",
    "check_strategy",
    "export_map",
    "load_map",
    "make_strategy",
    "plan_grasps",
    "register_env",
    "run_episode",
    "save_map",
    "write_outputs",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "DONE": "explorer.runtime.strategy:DONE",
    "EpisodeConfig": "explorer.runtime.config:EpisodeConfig",
    "EpisodeResult": "explorer.evaluation.episodes:EpisodeResult",
    "EpisodeRuntime": "explorer.runtime.episode:EpisodeRuntime",
    "ExplorerError": "explorer.exceptions:ExplorerError",
    "FreeSpace": "explorer.io.free_space:FreeSpace",
    "Grid": "explorer.map.voxel_map:Grid",
    "InvalidInputError": "explorer.exceptions:InvalidInputError",
    "MapFormatError": "explorer.exceptions:MapFormatError",
    "Options": "explorer.runtime.options:Options",
    "SetStatus": "explorer.sweeping.contact_sets:SetStatus",
    "SpaceSweepingEnv": "explorer.runtime.gym_env:SpaceSweepingEnv",
    "State": "explorer.map.voxel_map:State",
    "Strategy": "explorer.runtime.strategy:Strategy",
    "StrategyContext": "explorer.runtime.strategy:StrategyContext",
    "Sweeper": "explorer.sweeping.sweeper:Sweeper",
    "SweeperOptions": "explorer.sweeping.sweeper:SweeperOptions",
    "Tick": "explorer.runtime.strategy:Tick",
    "UnknownStrategyError": "explorer.exceptions:UnknownStrategyError",
    "VoxelMap": "explorer.map.voxel_map:VoxelMap",
    "available_strategies": "explorer.strategies.registry:available_strategies",
    "check_strategy": "explorer.strategies.check:check_strategy",
    "export_map": "explorer.io.export:export_map",
    "load_map": "explorer.io.map_io:load_map",
    "make_strategy": "explorer.strategies.registry:make_strategy",
    "plan_grasps": "explorer.grasping.planning:plan_grasps",
    "register_env": "explorer.runtime.gym_env:register",
    "run_episode": "explorer.evaluation.episodes:run_episode",
    "save_map": "explorer.io.map_io:save_map",
    "write_outputs": "explorer.evaluation.episodes:write_outputs",
})
