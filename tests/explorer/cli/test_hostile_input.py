"""Issue 16's cases through the real console script.

Each asserts the exit code (2 bad input, 1 failure), one stderr line, nothing on stdout and
the folder unchanged, for every subcommand (the numbers in the comments are the issue's).
"""

from __future__ import annotations

import os
import zipfile

import numpy as np
import pytest

from tests.explorer.cli.hostile import (
    claim_size,
    explorer,
    make_read_only,
    make_writable,
    refused,
    rewrite_member,
    snapshot,
    write_map,
)

RUN = ("run", "--budget", "0.2", "--strategy", "random", "--quiet")
BATCH_OK = 'budget = 0.2\nobjects = ["box"]\nstrategies = ["random"]\n'


@pytest.fixture
def mapdir(tmp_path):
    write_map(tmp_path / "m")
    return tmp_path / "m"


# 1. writing never replaces anything but a regular file
@pytest.mark.parametrize("make", ["symlink", "fifo", "dangling", "folder"])
def test_export_never_replaces_a_non_regular_file(tmp_path, mapdir, make):
    dest = tmp_path / "dest.ply"
    if make == "symlink":
        (tmp_path / "victim").write_text("keep")
        dest.symlink_to(tmp_path / "victim")
    elif make == "dangling":
        dest.symlink_to(tmp_path / "nowhere")
    elif make == "fifo":
        os.mkfifo(dest)
    else:
        dest.mkdir()
    refused(tmp_path, "export", str(mapdir / "map.npz"), "--format", "points.ply",
            "--out", str(dest), says="refusing to replace")
    if make == "symlink":
        assert (tmp_path / "victim").read_text() == "keep"


def test_run_refuses_a_folder_where_a_file_of_it_is_a_symlink(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (tmp_path / "victim").write_text("keep")
    (out / "map.npz").symlink_to(tmp_path / "victim")
    refused(tmp_path, *RUN, "--out", str(out), says="symbolic link")


def test_grasps_refuses_a_symlinked_grasps_png(tmp_path, mapdir):
    (mapdir / "grasps.png").symlink_to(tmp_path / "elsewhere.png")
    refused(tmp_path, "grasps", str(mapdir / "map.npz"), says="symbolic link")


# 3. grasps validates before it writes
def test_grasps_try_top_0_writes_nothing(tmp_path, mapdir):
    refused(tmp_path, "grasps", str(mapdir / "map.npz"), "--try", "--top", "0", says="--top")


def test_grasps_try_without_episode_json_writes_nothing(tmp_path, mapdir):
    (mapdir / "episode.json").unlink()
    refused(tmp_path, "grasps", str(mapdir / "map.npz"), "--try", says="episode.json")


# 4. and 5. --out that cannot be written, for every subcommand, before any work
OUT_CASES = {
    "run": RUN,
    "batch": ("batch", "GRID"),
    "compare": ("compare", "--objects", "box", "--strategies", "random", "--seeds", "0",
                "--budget", "0.2"),
    "reproduce": ("reproduce", "jentoft2011"),
    "grasps": ("grasps", "MAP"),
}


def _argv(tmp_path, mapdir, name):
    (tmp_path / "grid.toml").write_text(BATCH_OK)
    subst = {"GRID": str(tmp_path / "grid.toml"), "MAP": str(mapdir / "map.npz")}
    return [subst.get(a, a) for a in OUT_CASES[name]]


@pytest.mark.parametrize("name", sorted(OUT_CASES))
def test_out_an_existing_file_is_refused_before_any_work(tmp_path, mapdir, name):
    (tmp_path / "f").write_text("x")
    refused(tmp_path, *_argv(tmp_path, mapdir, name), "--out", str(tmp_path / "f"),
            says="not a folder")


@pytest.mark.parametrize("name", [*sorted(OUT_CASES), "export"])
def test_out_in_a_read_only_folder_is_refused_before_any_work(tmp_path, mapdir, name):
    ro = tmp_path / "ro"
    ro.mkdir()
    make_read_only(ro)
    try:
        if name == "export":
            argv = ["export", str(mapdir / "map.npz"), "--format", "bt", "--out",
                    str(ro / "x.bt")]
        else:
            argv = [*_argv(tmp_path, mapdir, name), "--out", str(ro / "sub")]
        refused(tmp_path, *argv, says="cannot be written")
    finally:
        make_writable(ro)


# 5. bad numbers are bad input, not internal failures
@pytest.mark.parametrize("argv, says", [
    (("--seed", "-5"), "--seed"),
    (("--seed", str(2**40)), "--seed"),
    (("--budget", "1e306"), "--budget"),
    (("--budget", "inf"), "--budget"),
    (("--resolution", "10"), "--resolution"),  # 10.
    (("--position", "5", "5"), "reaches"),  # 10. out of reach
    (("--scale", "1e-9"), "--scale"),  # 10.
    (("--scale", "1e6"), "--scale"),
])
def test_run_refuses_numbers_out_of_their_range(tmp_path, argv, says):
    refused(tmp_path, *RUN, "--out", str(tmp_path / "o"), *argv, says=says)


def test_bench_refuses_a_negative_seed(tmp_path):
    refused(tmp_path, "bench", "sim", "--seed", "-1", says="--seed")


# 5. and 10. mesh files: too many faces, garbage
@pytest.mark.slow
def test_a_mesh_over_the_simulators_limit_is_refused_with_the_limit(tmp_path):
    import trimesh

    trimesh.creation.icosphere(subdivisions=7, radius=0.03).export(tmp_path / "big.obj")
    line = refused(tmp_path, *RUN, "--object", str(tmp_path / "big.obj"), says="327680 faces")
    assert "at most 174762 faces" in line


@pytest.mark.parametrize("data", [os.urandom(3000), b"solid x\n" + bytes(range(128, 256)) * 20,
                                  b""])
def test_a_garbage_stl_is_one_plain_line(tmp_path, data):
    (tmp_path / "g.stl").write_bytes(data)
    line = refused(tmp_path, *RUN, "--object", str(tmp_path / "g.stl"))
    assert "g.stl" in line and "module" not in line.lower()


# 5. and 9. maps: corrupt, lying headers, zip bombs, malformed extra keys
def _corrupt_deflate(path):
    b = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as z:
        info = z.getinfo("states.npy")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra)
    for i in range(start + 2, start + info.compress_size - 2):
        b[i] ^= 0x5A
    path.write_bytes(bytes(b))


def _states_header_claims(path, shape):
    import io

    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": "|u1", "fortran_order": False, "shape": shape})
    rewrite_member(path, "states.npy", buf.getvalue() + bytes(1000))


MAP_CASES = {
    "corrupt deflate data": (_corrupt_deflate, "not a readable npz"),
    "header claiming 10^15 voxels": (lambda p: _states_header_claims(p, (10**5,) * 3), "claims"),
    "zip directory claiming 4.2 GB": (lambda p: claim_size(p, "states.npy", 4_200_000_000),
                                      "inflate to 4.2 GB"),
    "not a zip": (lambda p: p.write_bytes(b"PK\x03\x04 truncated"), "not a readable npz"),
}


@pytest.mark.parametrize("case", sorted(MAP_CASES))
@pytest.mark.parametrize("command", ["export", "grasps"])
def test_a_bad_map_file_is_refused_before_memory_is_spent(tmp_path, mapdir, case, command):
    mutate, says = MAP_CASES[case]
    mutate(mapdir / "map.npz")
    argv = ["export", str(mapdir / "map.npz"), "--format", "bt"] if command == "export" else [
        "grasps", str(mapdir / "map.npz")]
    refused(tmp_path, *argv, says=says)


BAD_KEYS = {
    "target_shape of strings": {"target_shape": np.array(["a", "b", "c"])},
    "target_shape 10^15 voxels": {"target_shape": np.array([10**5] * 3, np.int64)},
    "target_origin NaN": {"target_origin": np.array([np.nan, 0.0, 0.0])},
    "set offsets past the voxels": {"set_offsets": np.array([0, 99], np.int64)},
    "set status unknown": {"set_status": np.array([9], np.uint8)},
    "set voxels outside": {"set_voxels": np.array([10**9], np.int64)},
    "set normals of the wrong shape": {"set_normals": np.zeros((2, 2))},
}


@pytest.mark.parametrize("case", sorted(BAD_KEYS))
@pytest.mark.parametrize("command", ["export", "grasps"])
def test_malformed_extra_keys_are_refused_by_every_reader(tmp_path, case, command):
    path = write_map(tmp_path / "m", **BAD_KEYS[case])
    argv = ["export", str(path), "--format", "points.ply"] if command == "export" else [
        "grasps", str(path)]
    refused(tmp_path, *argv)


# 5. and 6. grids: checked whole before anything runs or is written
BAD_GRIDS = {
    "budget a string": 'budget = "x"\nobjects = ["box"]\n',
    "budget infinite": 'budget = inf\nobjects = ["box"]\nstrategies = ["random"]\n',
    "resolution 1e-9": BATCH_OK + "resolution = 1e-9\n",
    "negative seed": BATCH_OK + "seeds = [-1]\n",
    "unknown strategy": 'budget = 0.2\nobjects = ["box"]\nstrategies = ["nonsense"]\n',
    "bad cost": 'budget = 0.2\nobjects = ["box"]\nstrategies = ["planned"]\ncosts = ["zz=1"]\n',
    "cost for a strategy without one": BATCH_OK + 'costs = ["narrowing=1"]\n',
    "duplicate objects": 'budget = 0.2\nobjects = ["box", "box"]\nstrategies = ["random"]\n',
    "duplicate seeds": BATCH_OK + "seeds = [1, 1]\n",
}


@pytest.mark.parametrize("case", sorted(BAD_GRIDS))
def test_a_bad_grid_is_exit_2_and_writes_nothing(tmp_path, case):
    (tmp_path / "g.toml").write_text(BAD_GRIDS[case])
    refused(tmp_path, "batch", str(tmp_path / "g.toml"), "--out", str(tmp_path / "o"))


@pytest.mark.parametrize("make", ["binary", "folder", "missing", "fifo"])
def test_a_grid_that_is_not_a_text_file_is_exit_2(tmp_path, make):
    g = tmp_path / "g.toml"
    if make == "binary":
        g.write_bytes(bytes(range(256)) * 4)
    elif make == "folder":
        g.mkdir()
    elif make == "fifo":
        os.mkfifo(g)
    refused(tmp_path, "batch", str(g), "--out", str(tmp_path / "o"))


COMPARE = ("compare", "--objects", "box", "--budget", "0.2")


@pytest.mark.parametrize("argv", [
    ("--strategies", "nonsense", "--seeds", "0"),
    ("--strategies", "random", "--seeds", "-1"),
    ("--strategies", "random", "--seeds", "0", "0"),
    ("--strategies", "random", "random", "--seeds", "0"),
    ("--strategies", "planned", "--seeds", "0", "--costs", "zz=1"),
    ("--strategies", "random", "--seeds", "0", "--budget", "inf"),
    ("--strategies", "random", "--seeds", "0", "--workers", "0"),
])
def test_a_bad_comparison_is_exit_2_and_writes_nothing(tmp_path, argv):
    refused(tmp_path, *COMPARE, *argv, "--out", str(tmp_path / "o"))


def test_joining_tables_that_are_not_there_or_not_tables_is_exit_2(tmp_path):
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    refused(tmp_path, "compare", "--from-csv", str(tmp_path / "none.csv"), "--out",
            str(tmp_path / "o"), says="does not exist")
    refused(tmp_path, "compare", "--from-csv", str(tmp_path / "bad.csv"), "--out",
            str(tmp_path / "o"), says="not a comparison table")


# 7. a plug-in's SystemExit(0) is a failure, said in one line
QUIT = '''
from explorer import Strategy


class Quit(Strategy):
    name = "quit"

    def reset(self, ctx, obs):
        self.n = 0

    def next_command(self, tick, sweeper):
        self.n += 1
        if self.n > 20:
            raise SystemExit(0)
        return None
'''


def test_a_plugin_calling_sys_exit_0_fails_with_one_line(tmp_path):
    (tmp_path / "quitplug.py").write_text(QUIT)
    refused(tmp_path, *RUN[:-3], "--strategy", "quitplug:Quit", "--quiet", "--out",
            str(tmp_path / "o"), code=1, says="sys.exit(0)")


# 8. one line whatever the path holds; no banner; tracebacks only under --debug
def test_a_newline_in_a_path_stays_on_one_line(tmp_path):
    line = refused(tmp_path, "export", str(tmp_path / "a\nb.npz"), "--format", "bt")
    assert "a\\nb.npz" in line


@pytest.mark.slow
def test_an_internal_failure_is_one_line_and_the_traceback_is_under_debug(tmp_path, mapdir):
    (tmp_path / "quitplug.py").write_text(QUIT.replace("raise SystemExit(0)", "1 / 0"))
    argv = [*RUN, "--strategy", "quitplug:Quit", "--out", str(tmp_path / "o")]
    argv.remove("random")
    argv.remove("--strategy")
    line = refused(tmp_path, *argv, code=1)
    assert "ZeroDivisionError" in line and "--debug" in line
    r = explorer("--debug", *argv, cwd=tmp_path)
    assert r.returncode == 1 and "Traceback (most recent call last)" in r.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_a_good_run_into_an_existing_folder_keeps_others_files(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    before = snapshot(tmp_path)
    r = explorer(*RUN, "--out", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""  # no banner, no warning
    assert sorted(p.name for p in out.iterdir()) == [
        "episode.json", "map.npz", "map.png", "notes.txt", "object.obj", "trajectory.npz"]
    assert snapshot(tmp_path)["o/notes.txt"] == before["o/notes.txt"]


NOISY = '''
import warnings

import numpy as np

from explorer import DONE, Strategy


class Noisy(Strategy):
    name = "noisy"

    def reset(self, ctx, obs):
        self.n = 0

    def next_command(self, tick, sweeper):
        self.n += 1
        warnings.warn("a plug-in's own warning", UserWarning, stacklevel=1)
        np.log(np.zeros(1))  # RuntimeWarning: divide by zero
        return DONE if self.n > 5 else None
'''


@pytest.mark.slow
def test_warnings_do_not_reach_stderr_unless_debug(tmp_path):
    (tmp_path / "noisy.py").write_text(NOISY)
    argv = ["run", "--strategy", "noisy:Noisy", "--budget", "0.2", "--quiet"]
    r = explorer(*argv, "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    r = explorer("--debug", *argv, "--out", str(tmp_path / "o2"), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "UserWarning: a plug-in's own warning" in r.stderr
    assert "RuntimeWarning" in r.stderr
