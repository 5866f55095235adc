"""``map.npz`` (schema ``voxel-map/1``): atomic save and validating load.

The contract (DESIGN.md): ``schema`` (str), ``resolution`` (float64),
``origin`` (float64 (3,), outer corner of voxel (0, 0, 0) of ``states``),
``states`` (uint8 (nx, ny, nz), 0..3). ``states`` covers the sub-box that
holds every voxel that is not Unexplored (or one voxel if there is none).

Extra keys written here: ``target_origin`` and ``target_shape`` (the full
target volume, so a loaded map has its original extent), and the contact sets
(``set_status`` as uint8 codes, ``set_offsets``/``set_voxels`` as a ragged array
of linear keys into the target grid, ``set_normals``, ``set_spans``).
"""

from __future__ import annotations

import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from explorer.exceptions import MapFormatError
from explorer.io.safe_write import atomic_write
from explorer.map.voxel_map import Grid, VoxelMap
from explorer.sweeping.contact_sets import ContactSet, SetStatus

SCHEMA = "voxel-map/1"
#: Most bytes one array of a ``map.npz`` may inflate to (checked in the zip directory,
#: before anything is decompressed): a dense 1 m^3 target at 1 mm is 1 GB.
MAX_MEMBER_BYTES = 1 << 30
#: Most bytes all arrays together may inflate to.
MAX_TOTAL_BYTES = 3 << 29
STATUS_CODES = {
    SetStatus.OPEN: 0,
    SetStatus.LOCALIZED: 1,
    SetStatus.BOUNDING: 2,
    SetStatus.FALSE: 3,
}


def map_arrays(vmap: VoxelMap, sets: Sequence[ContactSet] = ()) -> dict[str, NDArray]:
    """The arrays of ``map.npz`` for ``vmap`` (and its contact sets)."""
    g = vmap.grid
    bounds = vmap.explored_bounds()
    if bounds is None:
        lo, hi = np.zeros(3, np.int64), np.ones(3, np.int64)
    else:
        lo, hi = bounds
    states = vmap.dense(lo, hi)
    sizes = np.array([s.size for s in sets], dtype=np.int64)
    nan3 = np.full(3, np.nan)
    return {
        "schema": np.array(SCHEMA),
        "resolution": np.array(g.resolution, dtype=np.float64),
        "origin": g.origin_array + lo * g.resolution,
        "states": states,
        "target_origin": g.origin_array,
        "target_shape": np.asarray(g.shape, dtype=np.int64),
        "set_status": np.array([STATUS_CODES[s.status] for s in sets], dtype=np.uint8),
        "set_offsets": np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
        "set_voxels": (
            np.concatenate([s.voxels for s in sets]) if sets else np.empty(0, np.int64)
        ).astype(np.int64),
        "set_normals": np.array(
            [s.normal if s.normal is not None else nan3 for s in sets], dtype=np.float64
        ).reshape(-1, 3),
        "set_spans": np.array(
            [np.nan if s.span is None else s.span for s in sets], dtype=np.float64
        ),
    }


def save_map(path: str | Path, vmap: VoxelMap, sets: Sequence[ContactSet] = ()) -> Path:
    """Write ``map.npz`` atomically (compressed); returns the path.

    The bytes depend only on the map: numpy stamps every member with the fixed
    zip epoch (1980-01-01), not the current time.
    """
    arrays = map_arrays(vmap, sets)
    p = Path(path)
    atomic_write(p, lambda f: np.savez_compressed(f, **arrays))  # type: ignore[arg-type]
    return p


def _fail(path: Path, why: str) -> MapFormatError:
    return MapFormatError(f"{path}: {why}")


def read_map_arrays(path: str | Path) -> dict[str, NDArray]:
    """Load and validate the arrays of a ``map.npz``.

    Raises:
        MapFormatError: missing file, not an npz, pickled objects, another schema,
            or keys with the wrong dtype, shape or values.
    """
    p = Path(path)
    if not p.is_file():
        raise _fail(p, "no such file")
    if not zipfile.is_zipfile(p):
        raise _fail(p, "not a readable npz file (not a zip archive)")
    _check_sizes(p)
    try:
        with np.load(p, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except ValueError as exc:
        if "pickle" in str(exc):
            raise _fail(p, f"refused to load (pickled objects are not allowed): {exc}") from exc
        raise _fail(p, f"not a readable npz file: {exc}") from exc
    except Exception as exc:  # zipfile and numpy raise many kinds on a damaged file
        raise _fail(p, f"not a readable npz file: {type(exc).__name__}: {exc}") from exc
    for key in ("schema", "resolution", "origin", "states"):
        if key not in arrays:
            raise _fail(p, f"missing key {key!r} (has {sorted(arrays)})")
    schema = arrays["schema"]
    if schema.dtype.kind != "U" or schema.shape != () or str(schema) != SCHEMA:
        raise _fail(p, f"schema is {schema!r}, expected {SCHEMA!r}")
    res = arrays["resolution"]
    if res.dtype != np.float64 or res.shape != () or not np.isfinite(res) or float(res) <= 0:
        raise _fail(p, f"resolution must be a positive float64 scalar, got {res!r}")
    origin = arrays["origin"]
    if origin.dtype != np.float64 or origin.shape != (3,) or not np.all(np.isfinite(origin)):
        raise _fail(p, f"origin must be 3 finite float64 values, got {origin!r}")
    states = arrays["states"]
    if states.dtype != np.uint8 or states.ndim != 3 or 0 in states.shape:
        raise _fail(
            p, f"states must be a non-empty 3-D uint8 array, got {states.dtype} {states.shape}"
        )
    if states.size and int(states.max()) > 3:
        raise _fail(p, f"states must be 0..3, found {int(states.max())}")
    return arrays


def _check_sizes(p: Path) -> None:
    """Refuse, from the zip directory and each array's header, what would not fit in memory."""
    try:
        with zipfile.ZipFile(p) as z:
            infos = z.infolist()
            total = sum(i.file_size for i in infos)
            for i in infos:
                if i.file_size > MAX_MEMBER_BYTES:
                    raise _fail(p, f"{i.filename} would inflate to {i.file_size / 1e9:.3g} GB "
                                f"(limit {MAX_MEMBER_BYTES / 1e9:.3g} GB); not loaded")
            if total > MAX_TOTAL_BYTES:
                raise _fail(p, f"the arrays would inflate to {total / 1e9:.3g} GB "
                            f"(limit {MAX_TOTAL_BYTES / 1e9:.3g} GB); not loaded")
            for i in infos:
                if i.filename.endswith(".npy"):
                    with z.open(i) as f:
                        fmt = np.lib.format
                        read = (fmt.read_array_header_1_0 if fmt.read_magic(f) == (1, 0)
                                else fmt.read_array_header_2_0)
                        shape, _, dtype = read(f, max_header_size=10000)
                    need = int(np.prod(shape, dtype=np.float64)) * max(dtype.itemsize, 1)
                    if need > i.file_size:
                        raise _fail(p, f"{i.filename} claims {shape} {dtype} ({need:.3g} bytes) "
                                    f"but holds {i.file_size} bytes")
    except MapFormatError:
        raise
    except Exception as exc:  # zipfile raises many kinds (encrypted, unknown compression, ...)
        raise _fail(p, f"not a readable npz file: {type(exc).__name__}: {exc}") from exc


def check_sets(p: Path, a: dict[str, NDArray], n_voxels: int) -> None:
    """Refuse ``set_*`` arrays that do not describe contact sets of a map of ``n_voxels``."""
    keys = ("set_status", "set_offsets", "set_voxels", "set_normals", "set_spans")
    present = [k for k in keys if k in a]
    if not present:
        return
    if len(present) != len(keys):
        raise _fail(p, f"contact sets need all of {list(keys)}, has {present}")
    status, offsets, voxels = a["set_status"], a["set_offsets"], a["set_voxels"]
    normals, spans = a["set_normals"], a["set_spans"]
    n = status.shape[0] if status.ndim == 1 else -1
    ok = (
        status.ndim == 1 and status.dtype.kind in "ui"
        and offsets.ndim == 1 and offsets.dtype.kind in "ui" and offsets.shape == (n + 1,)
        and voxels.ndim == 1 and voxels.dtype.kind in "ui"
        and normals.ndim == 2 and normals.shape == (n, 3) and normals.dtype.kind == "f"
        and spans.ndim == 1 and spans.shape == (n,) and spans.dtype.kind == "f"
    )
    if not ok:
        raise _fail(p, "contact sets (set_*) have the wrong dtype or shape")
    if n and (
        int(offsets[0]) != 0 or np.any(np.diff(offsets) < 0) or int(offsets[-1]) != voxels.size
        or int(status.max()) > max(STATUS_CODES.values())
    ):
        raise _fail(p, "contact sets (set_*) are inconsistent (offsets or status codes)")
    if voxels.size and (int(voxels.min()) < 0 or int(voxels.max()) >= n_voxels):
        raise _fail(p, "contact sets (set_*) name voxels outside the target volume")


def load_map(path: str | Path) -> tuple[VoxelMap, dict[str, NDArray]]:
    """Load a ``map.npz`` into a :class:`VoxelMap` over its target volume.

    Returns the map and all arrays of the file (for the extra keys).
    """
    p = Path(path)
    a = read_map_arrays(p)
    res = float(a["resolution"])
    states = a["states"]
    if "target_origin" in a and "target_shape" in a:
        t_origin = a["target_origin"]
        t_shape = a["target_shape"]
        if (
            t_origin.shape != (3,) or t_shape.shape != (3,) or t_origin.dtype.kind != "f"
            or t_shape.dtype.kind not in "ui" or not np.all(np.isfinite(t_origin))
            or np.any(t_shape <= 0)
        ):
            raise _fail(p, "target_origin/target_shape are malformed (3 finite floats, "
                        "3 positive integers)")
        grid = Grid(tuple(map(float, t_origin)), res, tuple(int(v) for v in t_shape))  # type: ignore[arg-type]
        offset = np.rint((a["origin"] - t_origin) / res).astype(np.int64)
        if np.any(offset < 0) or np.any(offset + states.shape > t_shape):
            raise _fail(p, "states do not lie inside the target volume")
    else:
        grid = Grid(tuple(map(float, a["origin"])), res, tuple(int(v) for v in states.shape))  # type: ignore[arg-type]
        offset = np.zeros(3, np.int64)
    check_sets(p, a, int(np.prod(np.asarray(grid.shape, dtype=np.float64))))
    vmap = VoxelMap(grid)
    ijk = np.argwhere(states != 0).astype(np.int64)
    if len(ijk):
        vmap.set_states(ijk + offset, states[ijk[:, 0], ijk[:, 1], ijk[:, 2]])
        vmap.compact()
    return vmap, a


def sets_from_arrays(arrays: dict[str, NDArray], only: SetStatus | None = None
                     ) -> list[ContactSet]:
    """The contact sets stored in a map file's ``set_*`` arrays (voxels, status, normal).

    ``only``: keep the sets of that status. Their voxels are linear keys of the target
    grid (:func:`load_map`'s). A file without sets gives none.
    """
    if "set_status" not in arrays:
        return []
    codes = {v: k for k, v in STATUS_CODES.items()}
    out = []
    offsets = arrays["set_offsets"]
    for i, code in enumerate(arrays["set_status"].tolist()):
        status = codes.get(int(code))
        if status is None or (only is not None and status is not only):
            continue
        voxels = arrays["set_voxels"][offsets[i] : offsets[i + 1]]
        s = ContactSet(i, 0.0, "", np.eye(4), voxels, len(voxels), status)
        s.normal = arrays["set_normals"][i]
        out.append(s)
    return out
