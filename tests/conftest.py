"""Every test session keeps the simulator's cache (convex pieces, hull files) to itself."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from sim.pieces import CACHE_ENV


@pytest.fixture(scope="session", autouse=True)
def _own_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """Point :func:`sim.pieces.cache_dir` at a fresh directory of the session's.

    Nothing is read from, or left in, the user's cache, so a run here costs what it
    costs on a new machine.
    """
    mp = pytest.MonkeyPatch()
    mp.setenv(CACHE_ENV, str(tmp_path_factory.mktemp("explorer-cache")))
    yield
    mp.undo()


_REPORTS: list[str] = []


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    """Keep the benchmark report a test attached (it comes back from xdist workers too)."""
    if report.when == "call":
        _REPORTS.extend(str(v) for k, v in report.user_properties if k == "bench_report")


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    """Print the quick benchmarks' ratios to the committed baseline: a report, never a test."""
    for text in _REPORTS:
        terminalreporter.section("benchmarks against notebooks/results/bench/baseline-quick.json")
        terminalreporter.write_line(text)
