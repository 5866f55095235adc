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
