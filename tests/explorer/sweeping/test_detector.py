"""The contact detector on a recorded snap-back trace and on synthetic signals."""

from pathlib import Path

import numpy as np
import pytest

from explorer.exceptions import InvalidInputError
from explorer.sweeping.detector import (
    ContactDetector,
    DetectorOptions,
    StallDetector,
    deflection_magnitude,
)
from sim.record_trace import load_trace

TRACE = Path(__file__).parents[2] / "data" / "snapback_trace.csv"


def _run(det, t, angles):
    return np.array([det.update(a, ti) for ti, a in zip(t, angles, strict=True)])


def test_recorded_snapback_is_not_read_as_contact():
    d = load_trace(TRACE)
    t = d["t"]
    angles = np.stack([d["finger_angle_x"], d["finger_angle_y"]], axis=1)
    truth = d["in_contact"] > 0.5
    mag = np.array([deflection_magnitude(a) for a in angles])
    # the trace holds a real snap-back: samples past the threshold with no contact
    snap = (mag >= np.deg2rad(15)) & ~truth
    assert snap.sum() >= 2
    flags = _run(ContactDetector(), t, angles)
    assert not np.any(flags & ~truth), "contact reported while the finger was free"
    assert np.all(flags[truth & (mag >= np.deg2rad(15.5))]), "a deep contact was missed"
    assert np.sum(np.diff(flags.astype(int)) == 1) == 2  # the edge press and the face touch
    # without the acceleration and rate tests the snap-back samples read as contact
    plain = ContactDetector(DetectorOptions(snapback_acceleration=1e12, snapback_rate=1e12))
    assert np.any(_run(plain, t, angles) & snap)


def test_a_finger_held_bent_after_a_jolt_is_in_contact_again():
    """Contact resumes once a deflection held past the threshold is steady again.

    A stroke held at 20 deg slips once (a fast 14-deg dip, read as a snap-back) and holds
    20 deg again, never falling under the release level.
    """
    t = np.arange(0.0, 1.0, 1 / 240)
    held = np.full(len(t), np.deg2rad(20.0))
    dip = (t >= 0.3) & (t < 0.32)
    held[dip] = np.deg2rad(20.0) - np.deg2rad(14.0) * np.sin(np.pi * (t[dip] - 0.3) / 0.02)
    angles = np.stack([held, np.zeros_like(t)], axis=1)
    det = ContactDetector()
    flags = _run(det, t, angles)
    assert det.snapbacks == 1  # the dip was read as a snap-back ...
    off = np.flatnonzero(~flags[t > 0.1]) / 240 + 0.1 + 1 / 240
    assert len(off) and off.min() >= 0.3 and off.max() < 0.4  # ... for well under 0.1 s
    assert flags[-1]
    # (a real snap-back is not held still: test_recorded_snapback_is_not_read_as_contact)


def test_threshold_with_hysteresis_under_noise():
    rng = np.random.default_rng(0)
    t = np.arange(0, 4, 1 / 240)
    # a slow press to 20 deg and back, plus bounded noise of 0.5 deg on each axis
    ramp = np.deg2rad(20) * np.clip(np.minimum(t, 4 - t) / 1.5, 0, 1)
    noise = rng.uniform(-1, 1, (len(t), 2)) * np.deg2rad(0.5)
    angles = np.stack([ramp, np.zeros_like(t)], 1) + noise
    flags = _run(ContactDetector(), t, angles)
    onsets = np.flatnonzero(np.diff(flags.astype(int)) == 1)
    releases = np.flatnonzero(np.diff(flags.astype(int)) == -1)
    assert len(onsets) == 1 and len(releases) == 1  # no chattering around the threshold
    assert ramp[onsets[0] + 1] >= np.deg2rad(14)
    assert ramp[releases[0] + 1] <= np.deg2rad(13)


def test_dropouts_and_repeated_times_keep_the_last_flag():
    det = ContactDetector()
    assert det.update([0.3, 0.0], 0.0) is True
    assert det.update([np.nan, np.nan], 0.01) is True
    assert det.update([0.0, 0.0], 0.0) is True  # not later than the last sample: ignored
    assert det.update([0.0, 0.0], 0.02) is False


def test_deflection_magnitude_is_the_relative_rotation_angle():
    rng = np.random.default_rng(1)
    for a, b in rng.uniform(-0.6, 0.6, (50, 2)):
        Rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
        Ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
        R = Rx @ Ry
        expected = np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
        assert deflection_magnitude([a, b]) == pytest.approx(expected, abs=1e-12)
        assert deflection_magnitude([b, a]) == pytest.approx(expected, abs=1e-12)


def test_bad_options_and_inputs():
    with pytest.raises(InvalidInputError, match="release"):
        DetectorOptions(threshold=0.1, release=0.2)
    with pytest.raises(InvalidInputError, match="window"):
        DetectorOptions(window=2)
    with pytest.raises(InvalidInputError, match="threshold"):
        DetectorOptions(threshold=float("nan"))
    with pytest.raises(InvalidInputError, match="2 angles"):
        deflection_magnitude([0.1, 0.2, 0.3])


def test_cached_fit_agrees_with_least_squares_on_irregular_samples():
    """The detector's rate and acceleration equal a plain lstsq quadratic fit."""
    import numpy as np

    from explorer.sweeping.detector import ContactDetector, deflection_magnitude

    rng = np.random.default_rng(5)
    det = ContactDetector()
    t, times, mags = 0.0, [], []
    for step in range(400):
        t += 1 / 240 if step % 7 else rng.uniform(0.5, 2.0) / 240  # some jitter
        angles = [0.2 * np.sin(3 * t) + rng.normal(0, 0.01), 0.1 * np.cos(2 * t)]
        det.update(angles, t)
        times.append(t)
        mags.append(deflection_magnitude(angles))
        tw = np.asarray(times[-det.options.window :]) - t
        if len(tw) < 3:
            continue
        A = np.stack([np.ones(len(tw)), tw, 0.5 * tw * tw], axis=1)
        coef, *_ = np.linalg.lstsq(A, np.asarray(mags[-det.options.window :]), rcond=None)
        assert abs(det.rate - coef[1]) <= 1e-6 * max(1.0, abs(coef[1]))
        assert abs(det.acceleration - coef[2]) <= 1e-6 * max(1.0, abs(coef[2]))


def test_stall_channel_has_a_threshold_and_a_release():
    d = StallDetector(0.003)
    assert d.release == pytest.approx(0.0015)
    flags = [d.update(lag) for lag in (0.0004, 0.0029, 0.0030, 0.0020, 0.0016, 0.0014, 0.0029)]
    assert flags == [False, False, True, True, True, False, False]
    assert d.update(float("nan")) is False and d.lag == pytest.approx(0.0029)  # dropout: kept
    d.update(0.004)
    assert d.update(float("inf")) is True  # not finite either: the flag stays
    for bad in (0.0, -0.001, float("nan"), "3 mm"):
        with pytest.raises(InvalidInputError, match="stall threshold"):
            StallDetector(bad)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="must not exceed"):
        StallDetector(0.003, release=0.004)
