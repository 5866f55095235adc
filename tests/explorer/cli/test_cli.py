"""The command line: exit codes, one-line errors, JSON output."""

import json
import subprocess
import sys

import pytest

from explorer import cli


def test_unknown_command_and_benchmark_exit_2_with_one_line(capsys):
    for argv in (["frobnicate"], ["bench", "nothing"], ["bench"], []):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("explorer: error:")


@pytest.mark.slow
def test_bench_sim_prints_one_json_line():
    out = subprocess.run(
        [sys.executable, "-m", "explorer.cli", "bench", "sim"],
        capture_output=True, text=True, timeout=600, check=True,
    )  # fmt: skip
    lines = out.stdout.strip().splitlines()
    assert len(lines) == 1
    result = json.loads(lines[0])
    assert result["benchmark"] == "sim" and result["real_time_factor"] > 0


def test_grasps_on_a_map_without_localized_surface_says_so_and_exits_0(tmp_path, capsys):
    from explorer.io.map_io import save_map
    from explorer.map.voxel_map import VoxelMap

    path = save_map(tmp_path / "map.npz", VoxelMap.from_bounds([0.4, -0.1, 0], [0.6, 0.1, 0.2]))
    assert cli.main(["grasps", str(path), "--json"]) == 0
    line = capsys.readouterr().out.strip().splitlines()
    assert len(line) == 1
    result = json.loads(line[0])
    assert result["grasps"] == 0 and "no grasps" in result["message"]
    assert json.loads((tmp_path / "grasps.json").read_text()) == []


def test_grasps_refuses_other_formats_with_exit_2(tmp_path, capsys):
    other = tmp_path / "map.bt"
    other.write_bytes(b"# Octomap")
    assert cli.main(["grasps", str(other)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "format" in err[0]
    assert not (tmp_path / "grasps.json").exists()
