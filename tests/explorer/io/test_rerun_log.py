"""Entities of a recording (explorer.io.rerun_log)."""

from __future__ import annotations

import numpy as np


def test_quaternions_match_pinocchio_near_every_branch():
    import pinocchio as pin

    from explorer.io.rerun_log import quaternions_xyzw

    rng = np.random.default_rng(1)
    # small, large and near-pi rotations: each branch of Shepperd's method
    Rs = np.array([pin.exp3(rng.normal(size=3) * s) for s in (1e-4, 1.0, 3.1, 3.14159) * 25])
    q = quaternions_xyzw(Rs)
    ref = np.array([pin.Quaternion(R).coeffs() for R in Rs])  # x y z w
    err = np.minimum(np.abs(q - ref).max(axis=1), np.abs(q + ref).max(axis=1))  # q ~ -q
    assert err.max() < 1e-12
