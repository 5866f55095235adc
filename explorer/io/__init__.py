"""Files and queries other tools read: ``map.npz``, exports, ``map.png``, free space, ``.rrd``.

Rerun recordings of episodes (``.rrd``) and the ``trajectory.npz`` they are replayed from.

May import :mod:`explorer.map`, :mod:`explorer.sweeping` and :mod:`explorer.runtime` (the
recorder observes the loop); never evaluation or grasping.
"""

from typing import TYPE_CHECKING

from planners.plugins import lazy_exports

if TYPE_CHECKING:
    from explorer.io.export import export_map
    from explorer.io.figures import plot_map
    from explorer.io.free_space import FreeSpace
    from explorer.io.map_io import load_map, map_arrays, read_map_arrays, save_map
    from explorer.io.recording import EpisodeRecorder
    from explorer.io.safe_write import atomic_write, check_folder, staged
    from explorer.io.trajectory import replay

__all__ = [
    "EpisodeRecorder",
    "FreeSpace",
    "atomic_write",
    "check_folder",
    "export_map",
    "load_map",
    "map_arrays",
    "plot_map",
    "read_map_arrays",
    "replay",
    "save_map",
    "staged",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "EpisodeRecorder": "explorer.io.recording:EpisodeRecorder",
    "FreeSpace": "explorer.io.free_space:FreeSpace",
    "atomic_write": "explorer.io.safe_write:atomic_write",
    "export_map": "explorer.io.export:export_map",
    "load_map": "explorer.io.map_io:load_map",
    "map_arrays": "explorer.io.map_io:map_arrays",
    "plot_map": "explorer.io.figures:plot_map",
    "read_map_arrays": "explorer.io.map_io:read_map_arrays",
    "replay": "explorer.io.trajectory:replay",
    "save_map": "explorer.io.map_io:save_map",
    "check_folder": "explorer.io.safe_write:check_folder",
    "staged": "explorer.io.safe_write:staged",
})
