"""The target volume as a camera gives it: the prior's error model and an explicit box."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from explorer.cli.main import main
from explorer.exceptions import InvalidInputError
from explorer.runtime.config import EpisodeConfig
from explorer.runtime.episode import EpisodeRuntime, object_bounds
from explorer.runtime.prior import PRIOR_MARGIN_RANGE, camera_prior, explicit_prior

LO, HI = np.array([0.47, -0.02, 0.0]), np.array([0.53, 0.02, 0.08])


def test_camera_prior_grows_each_side_by_a_seeded_draw_in_range_clipped_at_the_table() -> None:
    seen = []
    for seed in range(50):
        p = camera_prior(LO, HI, seed)
        m = np.asarray(p.margins)
        assert np.all((m >= PRIOR_MARGIN_RANGE[0]) & (m <= PRIOR_MARGIN_RANGE[1]))
        assert np.allclose(p.lo[:2], LO[:2] - m[:2]) and np.allclose(p.hi, HI + m[3:])
        assert p.lo[2] == 0.0  # the object rests on the table: its -z side is cut there
        assert np.all(p.lo <= LO) and np.all(p.hi >= HI)
        seen.append(m)
    assert np.array_equal(camera_prior(LO, HI, 7).margins, camera_prior(LO, HI, 7).margins)
    spread = np.ptp(np.asarray(seen), axis=0)
    assert np.all(spread > 0.02)  # the draws cover the range, side by side independently
    assert p.to_json()["model"] == "camera" and len(p.to_json()["margins_m"]) == 6


def test_an_explicit_target_must_hold_the_object() -> None:
    ok = explicit_prior([0.4, -0.1, 0.0], [0.6, 0.1, 0.2], LO, HI)
    assert ok.model == "explicit" and ok.to_json() == {"model": "explicit"}
    with pytest.raises(InvalidInputError, match="does not hold the object"):
        explicit_prior([0.5, -0.1, 0.0], [0.6, 0.1, 0.2], LO, HI)
    with pytest.raises(InvalidInputError, match="X0 < X1"):
        explicit_prior([0.6, -0.1, 0.0], [0.4, 0.1, 0.2])
    with pytest.raises(InvalidInputError):
        EpisodeConfig(target_prior=(0.04, 0.01))


def test_the_runtime_draws_the_prior_from_the_true_box_and_the_strategy_sees_only_it() -> None:
    cfg = EpisodeConfig(seed=3, budget=1.0)
    with EpisodeRuntime(cfg) as rt:
        lo, hi = object_bounds(rt.world)
        assert np.allclose(lo, LO, atol=1e-9) and np.allclose(hi, HI, atol=1e-9)
        want = camera_prior(lo, hi, 3)
        assert np.array_equal(rt.context.target_lo, want.lo)
        assert np.array_equal(rt.context.target_hi, want.hi)
        assert not hasattr(rt.context, "object_box")


def test_run_records_the_target_and_refuses_one_that_misses_the_object(tmp_path: Path,
                                                                       capsys) -> None:
    out = tmp_path / "ep"
    args = ["run", "--strategy", "scripted", "--budget", "0.5", "--quiet", "--out", str(out)]
    assert main([*args, "--target", "0.42", "-0.07", "0", "0.58", "0.07", "0.12"]) == 0
    ep = json.loads((out / "episode.json").read_text())
    assert ep["target_volume"] == {"lo": [0.42, -0.07, 0.0], "hi": [0.58, 0.07, 0.12]}
    assert ep["target_prior"] == {"model": "explicit"}
    assert ep["config"]["target"] == [[0.42, -0.07, 0.0], [0.58, 0.07, 0.12]]
    capsys.readouterr()
    bad = tmp_path / "bad"
    args[-1] = str(bad)
    assert main([*args, "--target", "0.5", "-0.07", "0", "0.58", "0.07", "0.12"]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not hold the object" in err[0]
    assert not bad.exists()
