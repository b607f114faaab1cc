"""The chunked link momentum residual equals the sample-by-sample monitor, regular or irregular sampling."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from elasticjoint import ElasticRobot, Measurement
from elasticjoint.model.friction import CoulombViscousFriction
from elasticjoint.monitors import MomentumResidual
from elasticjoint.monitors.stream import LinkMomentumStream

DATA = Path(__file__).parents[1] / "data"


@pytest.fixture(scope="module")
def iiwa() -> ElasticRobot:
    return ElasticRobot.from_urdf(DATA / "iiwa14.urdf", motor_inertia=1.0, joint_stiffness=1.0,
                                  link_friction=CoulombViscousFriction(0.5, 2.0, 0.01))


@pytest.mark.parametrize("jitter", [0.0, 0.3])
def test_chunks_equal_the_sample_monitor(iiwa, jitter):
    rng = np.random.default_rng(3)
    N = 600
    t = np.cumsum(1e-3 * (1.0 + jitter * rng.uniform(-1, 1, N)))
    q = 0.4 * np.sin(np.outer(t, np.arange(1, 8)))
    dq = 0.4 * np.cos(np.outer(t, np.arange(1, 8))) * np.arange(1, 8)
    tau = rng.normal(0.0, 5.0, (N, 7))
    mon = MomentumResidual(iiwa, gain=[50, 60, 70, 80, 90, 100, 110])
    ref = np.array([mon.update(float(t[k]), Measurement(t[k], q[k], dq[k], q[k], dq[k], tau[k]), np.zeros(7))
                    for k in range(N)])
    stream = LinkMomentumStream(iiwa, gain=[50, 60, 70, 80, 90, 100, 110])
    cuts = [0, 1, 57, 300, 301, 600]
    got = np.vstack([stream.update(t[a:b], q[a:b], dq[a:b], tau[a:b]) for a, b in zip(cuts[:-1], cuts[1:], strict=True)])
    assert np.abs(ref).max() > 1.0
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-8 * np.abs(ref).max())


def test_reset_restarts_from_zero(iiwa):
    stream = LinkMomentumStream(iiwa)
    t = np.arange(5) * 1e-3
    z = np.zeros((5, 7))
    stream.update(t, z + 0.1, z + 0.2, z + 3.0)
    stream.reset()
    r = stream.update(t + 1.0, z + 0.1, z + 0.2, z + 3.0)
    assert np.all(r[0] == 0.0) and np.abs(r[1:]).max() > 0.0
