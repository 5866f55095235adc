"""Helpers of the hostile-input tests: the real console script, folder snapshots, bad maps."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

_script = Path(sys.executable).with_name("explorer")
#: The real console script (``python -m explorer.cli`` where it is not installed beside Python).
EXPLORER = [str(_script)] if _script.exists() else [sys.executable, "-m", "explorer.cli"]
ROOT = os.geteuid() == 0


def snapshot(folder: Path) -> dict[str, tuple]:
    """Every entry under ``folder``: kind, size, mtime, and a symlink's target."""
    out = {}
    for p in sorted(folder.rglob("*")):
        st = os.lstat(p)
        link = os.readlink(p) if stat.S_ISLNK(st.st_mode) else None
        out[str(p.relative_to(folder))] = (stat.S_IFMT(st.st_mode), st.st_size, st.st_mtime_ns,
                                           link)
    return out


def explorer(*argv: str, cwd: Path, timeout: float = 240) -> subprocess.CompletedProcess:
    """Run the console script; stdin closed, as CI runs it."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONWARNINGS", "EXPLORER_DEBUG")}
    return subprocess.run([*EXPLORER, *argv], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL, env=env)


def refused(tmp: Path, *argv: str, code: int = 2, says: str = "") -> str:
    """Run ``argv``; assert exit ``code``, one stderr line, no stdout, ``tmp`` unchanged."""
    before = snapshot(tmp)
    r = explorer(*argv, cwd=tmp)
    lines = r.stderr.splitlines()
    kinds = ("explorer: error:",) if code == 2 else ("explorer: failed:",
                                                      "explorer: internal error:")
    assert r.returncode == code, r.stderr
    assert len(lines) == 1 and lines[0].startswith(kinds), r.stderr
    assert r.stdout == ""
    assert snapshot(tmp) == before
    assert says in lines[0], lines[0]
    return lines[0]


def make_read_only(folder: Path) -> None:
    """``folder`` made read-only for real: mode 0555, and immutable too when we are root.

    Root writes through permission bits, so a root test also sets the immutable
    attribute (``chattr +i``), which stops root as well; undone by :func:`make_writable`.
    """
    folder.chmod(0o555)
    if ROOT:
        r = subprocess.run(["chattr", "+i", str(folder)], capture_output=True, text=True)
        if r.returncode != 0:
            pytest.skip(f"running as root and chattr +i failed ({r.stderr.strip()}): a "
                        "read-only folder cannot be made here")


def make_writable(folder: Path) -> None:
    """Undo :func:`make_read_only`."""
    if ROOT:
        subprocess.run(["chattr", "-i", str(folder)], capture_output=True)
    folder.chmod(0o755)


def map_arrays() -> dict[str, np.ndarray]:
    """The arrays of a small valid map with one localized contact set."""
    from explorer.io.map_io import map_arrays as arrays_of
    from explorer.map.voxel_map import VoxelMap
    from explorer.sweeping.contact_sets import ContactSet, SetStatus

    vmap = VoxelMap.from_bounds([0.44, -0.04, 0.0], [0.56, 0.04, 0.1], resolution=0.004)
    ijk = np.array([[i, j, k] for i in range(5, 25) for j in range(3, 17) for k in range(0, 20)])
    vmap.set_states(ijk, np.full(len(ijk), 1, np.uint8))
    vmap.set_states(np.array([[15, 10, 22]]), np.array([3], np.uint8))
    keys = np.ravel_multi_index(([15], [10], [22]), vmap.grid.shape).astype(np.int64)
    s = ContactSet(0, 0.0, "distal", np.eye(4), keys, 1, SetStatus.LOCALIZED)
    s.normal = np.array([0.0, 0.0, 1.0])
    return arrays_of(vmap, [s])


def write_map(folder: Path, episode: bool = True, **change: np.ndarray) -> Path:
    """``folder/map.npz`` (with ``change`` applied) and its ``episode.json``; the map's path."""
    folder.mkdir(parents=True, exist_ok=True)
    a = map_arrays()
    a.update(change)
    np.savez_compressed(folder / "map.npz", **a)
    if episode:
        doc = {"object": {"kind": "box", "size": [0.06, 0.04, 0.08], "position": [0.5, 0.0],
                          "yaw": 0.0, "scale": 1.0}}
        (folder / "episode.json").write_text(json.dumps(doc))
    return folder / "map.npz"


def rewrite_member(path: Path, name: str, data: bytes) -> None:
    """Replace member ``name`` of the zip at ``path`` by ``data`` (deflated)."""
    with zipfile.ZipFile(path) as z:
        members = {i.filename: z.read(i) for i in z.infolist()}
    members[name] = data
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for k, v in members.items():
            z.writestr(k, v)


def claim_size(path: Path, name: str, size: int) -> None:
    """Make the zip directory of ``path`` claim that member ``name`` inflates to ``size``."""
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as z:
        info = z.getinfo(name)
    pos = 0
    while True:
        pos = data.find(b"PK\x01\x02", pos)
        assert pos >= 0, "member not in the central directory"
        n = int.from_bytes(data[pos + 28:pos + 30], "little")
        if data[pos + 46:pos + 46 + n].decode() == info.filename:
            data[pos + 24:pos + 28] = size.to_bytes(4, "little")
            break
        pos += 4
    path.write_bytes(bytes(data))
