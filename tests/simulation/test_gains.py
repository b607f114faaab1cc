"""Tests of elasticjoint.simulation.gains: motor PD gains for a closed-loop bandwidth on any robot."""


from __future__ import annotations

import numpy as np
import pytest
from _runs import READY

from elasticjoint import ParameterError
from elasticjoint.simulation.control import ControlGains
from elasticjoint.simulation.gains import motor_pd_gains


def test_motor_pd_gains(panda):
    g = motor_pd_gains(panda, READY, bandwidth=20.0)
    m = panda.motor_inertia + np.diag(panda.mass_matrix(READY))
    np.testing.assert_allclose(g.kp, 400.0 * m)
    np.testing.assert_allclose(g.kd, 40.0 * m)
    assert isinstance(g, ControlGains)
    with pytest.raises(ParameterError, match="K_D T / B"):
        motor_pd_gains(panda, READY, bandwidth=2000.0)
