"""Tests of elasticjoint.logs.deflection: the link's position and velocity from the motor's and the joint torque."""

from __future__ import annotations

import numpy as np
import pytest

from elasticjoint.errors import ParameterError
from elasticjoint.logs.deflection import LinkFromMotor


def test_a_torque_ramp_gives_the_exact_deflection_rate_after_the_filter_settles():
    t = np.arange(0.0, 1.0, 1e-3)
    tau = np.column_stack([5.0 + 40.0 * t, np.full(t.size, 3.0)])  # [Nm]: 40 Nm/s on joint 1
    theta = np.column_stack([0.2 + 0.5 * t, -0.1 + 0 * t])
    dtheta = np.column_stack([np.full(t.size, 0.5), np.zeros(t.size)])
    c = np.array([1e-4, 0.0])  # [rad/Nm]
    link = LinkFromMotor(c, 1e-3)
    parts = [link.update(t[a : a + 137], theta[a : a + 137], dtheta[a : a + 137], tau[a : a + 137])
             for a in range(0, t.size, 137)]  # chunked
    q = np.vstack([p[0] for p in parts])
    dq = np.vstack([p[1] for p in parts])
    np.testing.assert_allclose(q[:, 0], theta[:, 0] - 1e-4 * tau[:, 0], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(q[:, 1], theta[:, 1])  # compliance 0: unchanged
    settled = t > 0.1
    np.testing.assert_allclose(dq[settled, 0], 0.5 - 1e-4 * 40.0, rtol=0, atol=1e-6)  # 0.025 % of the correction
    np.testing.assert_array_equal(dq[:, 1], 0.0)
    link.reset()
    _, dq0 = link.update(t[:1], theta[:1], dtheta[:1], tau[:1])
    assert dq0[0, 0] == 0.5  # a new segment starts at rest: no rate from the previous one


def test_bad_compliance_or_cutoff_is_refused():
    with pytest.raises(ParameterError, match="compliance"):
        LinkFromMotor(np.array([-1e-4]), 1e-3)
    with pytest.raises(ParameterError, match="cutoff"):
        LinkFromMotor(np.array([1e-4]), 1e-3, cutoff=600.0)
