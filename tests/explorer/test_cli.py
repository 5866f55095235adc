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
