# Copyright 2026 manip_dynamics contributors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.


"""Tests of tools.demo_motion: the demo motion stays inside limits, qd is its derivative.

qd and qdd are compared with central finite differences of q, and the
limits with each model's own position limits, for both shipped robots and
for joints without limits.
"""

import numpy as np
import pytest

from checks import assert_allclose
from manip_dynamics import DynamicsModel
from manip_dynamics.tools.demo_motion import SinusoidTrajectory
from manip_dynamics.tools.demo_motion import wrench_is_on

T = np.linspace(0.0, 120.0, 24001)


@pytest.mark.parametrize('robot', ['panda', 'ur5'])
def test_strictly_inside_the_limits(robot):
    """Over two minutes every joint stays inside its limits with a margin."""
    model = DynamicsModel.from_robot_name(robot)
    lower, upper = model.position_limits
    q, _, _ = SinusoidTrajectory.from_model(model).sample(T)
    assert q.shape == (T.size, model.n)
    margin = 0.3 * (upper - lower) / 2
    assert np.all(q > lower + margin), f'{robot}: q comes within 30 % of the lower limits'
    assert np.all(q < upper - margin), f'{robot}: q comes within 30 % of the upper limits'
    assert np.all(q.max(axis=0) - q.min(axis=0) > 0.1), f'{robot}: some joint barely moves'


def test_velocity_and_acceleration_are_the_derivatives():
    """qd = dq/dt and qdd = dqd/dt, by central differences."""
    trajectory = SinusoidTrajectory([-2.0, -1.0, 0.0], [2.0, 1.0, 0.5])
    h = 1e-5
    for t in (0.0, 1.3, 17.9, 60.25):
        q, qd, qdd = trajectory.sample(t)
        q_plus, qd_plus, _ = trajectory.sample(t + h)
        q_minus, qd_minus, _ = trajectory.sample(t - h)
        assert_allclose(qd, (q_plus - q_minus) / (2 * h), atol=1e-8, msg=f'qd at t={t}')
        assert_allclose(qdd, (qd_plus - qd_minus) / (2 * h), atol=1e-8, msg=f'qdd at t={t}')


def test_scalar_and_array_times_agree():
    """Sampling one time gives the row of sampling many."""
    trajectory = SinusoidTrajectory([-1.0] * 4, [1.0] * 4)
    q, qd, qdd = trajectory.sample(T[:50])
    for k in (0, 17, 49):
        qk, qdk, qddk = trajectory.sample(T[k])
        assert_allclose(q[k], qk, atol=0.0, msg='q')
        assert_allclose(qd[k], qdk, atol=0.0, msg='qd')
        assert_allclose(qdd[k], qddk, atol=0.0, msg='qdd')


def test_unlimited_joints_swing_about_zero_within_the_cap():
    """A continuous joint (no limits) moves about 0, at most max_amplitude away."""
    trajectory = SinusoidTrajectory([-np.inf, -3.0], [np.inf, 3.0], max_amplitude=0.8)
    q, _, _ = trajectory.sample(T)
    assert np.all(np.isfinite(q))
    assert np.all(np.abs(q) <= 0.8 + 1e-12)
    assert np.abs(q[:, 0]).max() > 0.3


def test_rejects_bad_arguments():
    """fill outside (0, 1) or mismatched limits are refused."""
    with pytest.raises(ValueError, match='fill'):
        SinusoidTrajectory([-1.0], [1.0], fill=1.0)
    with pytest.raises(ValueError, match='limits'):
        SinusoidTrajectory([-1.0, -1.0], [1.0])


def test_wrench_switching():
    """The wrench is on for `on` seconds, then off for `off`, from t = 0; 0 means never/always."""
    t = np.array([0.0, 1.99, 2.0, 3.99, 4.0, 5.5])
    assert wrench_is_on(t, 2.0, 2.0).tolist() == [True, True, False, False, True, True]
    assert not wrench_is_on(t, 0.0, 2.0).any()
    assert wrench_is_on(t, 2.0, 0.0).all()
