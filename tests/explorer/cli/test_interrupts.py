"""SIGINT, SIGTERM and SIGKILL on short real episodes of the console script (issue 16, case 2).

SIGINT and SIGTERM, mid-episode or while the files are being written, leave the output
folder as it was (exit 130 and 143, one stderr line); SIGKILL cannot be caught, so its
temporary stays, and the next run into that folder removes it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from tests.explorer.cli.hostile import EXPLORER, explorer, snapshot

pytestmark = pytest.mark.slow

MARK = '''
import os
from pathlib import Path

from explorer import Strategy


class Mark(Strategy):
    """Idles; on its first command it creates the file named by $MARK (the episode runs)."""

    name = "mark"

    def reset(self, ctx, obs):
        self.sent = False

    def next_command(self, tick, sweeper):
        if not self.sent:
            Path(os.environ["MARK"]).touch()
            self.sent = True
        return None
'''


def _start(tmp: Path, *argv: str) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}
    env["MARK"] = str(tmp / "mark")
    return subprocess.Popen([*EXPLORER, *argv], cwd=tmp, env=env, stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(proc: subprocess.Popen, found, timeout: float = 180.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        if found():
            return True
        time.sleep(0.001)
    return False


def _temporaries(out: Path) -> list[str]:
    return [p.name for p in out.iterdir() if ".explorer-" in p.name] if out.is_dir() else []


def _finish(proc: subprocess.Popen) -> tuple[int, list[str]]:
    try:
        _, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        pytest.fail(f"no exit 120 s after the signal: {err[-3000:]}")
    return proc.returncode, err.splitlines()


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_mid_episode_leaves_the_folder_as_it_was(tmp_path, sig, code):
    (tmp_path / "mark_strategy.py").write_text(MARK)
    out = tmp_path / "o"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    proc = _start(tmp_path, "run", "--strategy", "mark_strategy:Mark", "--budget", "60",
                  "--quiet", "--out", str(out))
    assert _wait_for(proc, (tmp_path / "mark").exists), proc.communicate()[1]
    (tmp_path / "mark").unlink()
    before = snapshot(tmp_path)
    proc.send_signal(sig)
    rc, err = _finish(proc)
    assert rc == code, err
    assert len(err) == 1 and err[0].startswith("explorer: interrupted:"), err
    assert "output folder is as it was" in err[0]
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_while_the_files_are_written_leaves_none(tmp_path, sig, code):
    out = tmp_path / "o"
    hits = 0
    for _ in range(3):  # the writing takes a few tenths of a second: a late signal may miss it
        proc = _start(tmp_path, "run", "--strategy", "random", "--budget", "0.3", "--quiet",
                      "--out", str(out))
        writing = _wait_for(proc, lambda: bool(_temporaries(out)))
        if writing:
            proc.send_signal(sig)
        rc, err = _finish(proc)
        if not writing or rc == 0:  # finished before the signal: nothing to check
            assert rc == 0, err
            for p in out.iterdir():
                p.unlink()
            out.rmdir()
            continue
        hits += 1
        assert rc == code, err
        assert len(err) == 1 and "output folder is as it was" in err[0], err
        assert not out.exists(), sorted(os.listdir(out))  # not even the folder it made
        break
    assert hits == 1, "the signal never landed while the files were written"


def test_sigkill_leaves_a_temporary_that_the_next_run_removes(tmp_path):
    out = tmp_path / "o"
    proc = _start(tmp_path, "run", "--strategy", "random", "--budget", "0.3", "--quiet",
                  "--out", str(out))
    assert _wait_for(proc, lambda: bool(_temporaries(out))), proc.communicate()[1]
    proc.kill()
    proc.wait(timeout=60)
    left = _temporaries(out)
    assert left and not (out / "episode.json").exists()
    r = explorer("run", "--strategy", "random", "--budget", "0.2", "--quiet", "--out", str(out),
                 cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert _temporaries(out) == []
    assert sorted(p.name for p in out.iterdir()) == [
        "episode.json", "map.npz", "map.png", "object.obj", "trajectory.npz"]
