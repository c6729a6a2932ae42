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

"""The check and the time scale against brute-force searches over the stretch.

The brute force evaluates the efforts of the stretched trajectory (EffortSplit.efforts,
the exact sum at that k, tanh included) on a dense grid of u = 1/k in (0, 1], takes the
first u where an effort exceeds its limit, and bisects between it and the grid point
before: the closed forms and the monotone-piece search must agree with it, never below.
"""

import math

import numpy as np
import pytest

from manip_dynamics import DynamicsModel
from manip_dynamics.core.friction import Friction
from manip_dynamics.core.trajectory import fit
from manip_dynamics.core.trajectory.efforts import EffortSplit
from manip_dynamics.core.trajectory.efforts import PathDynamics
from manip_dynamics.core.trajectory.points import Trajectory
from trajectories import PANDA_A
from trajectories import PANDA_B
from trajectories import PANDA_COULOMB
from trajectories import PANDA_VISCOUS
from trajectories import rest_to_rest


def brute_force_scale(split, limits, grid=4000):
    """Return the smallest k >= 1 after which no stretch exceeds, by search."""
    def exceeds(u):
        return bool((fit.limit_ratios(split.efforts(1.0 / u), limits) > 1.0).any())

    us = np.linspace(0.0, 1.0, grid + 1)[1:]
    over = [exceeds(u) for u in us]
    if not any(over):
        return 1.0
    j = over.index(True)
    lo, hi = (0.0 if j == 0 else us[j - 1]), us[j]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if exceeds(mid) else (mid, hi)
    return math.inf if hi < 1e-12 else 1.0 / hi


def test_first_exceed_against_sampling():
    """The first u > 0 where a quadratic turns positive, for 600 random quadratics."""
    rng = np.random.default_rng(0)
    c = rng.normal(size=(3, 600)) * rng.choice([0.0, 0.1, 1.0, 10.0], (3, 600))
    u = fit.first_exceed(*c)
    grid = np.linspace(0.0, 3.0, 15001)
    values = c[0][:, None] + c[1][:, None] * grid + c[2][:, None] * grid ** 2
    for i in range(600):
        positive = np.flatnonzero(values[i, 1:] > 0.0)
        expected = grid[1:][positive[0]] if positive.size else math.inf
        if c[0, i] > 0.0:
            expected = 0.0
        if math.isinf(expected):
            assert u[i] > 2.9999, f'{c[:, i]}: {u[i]}, sampling finds none below 3'
        else:
            assert expected - 2e-4 - 1e-12 <= u[i] <= expected + 1e-12, (c[:, i], u[i], expected)


@pytest.mark.parametrize('eps', [0.0, 0.3, 0.02])
def test_exit_points_against_sampling(eps):
    """Per (point, joint), the first u in (0, 1] exceeding the limit, hump shapes included."""
    rng = np.random.default_rng(7)
    m = 160
    friction = Friction([2.0], [1.5], eps)
    g = rng.uniform(-3.0, 3.0, (m, 1))
    qd = rng.normal(size=(m, 1)) * rng.choice([0.01, 0.1, 1.0, 5.0], (m, 1))
    qd[:10] = 0.0
    d = rng.normal(size=(m, 1)) * rng.choice([0.1, 1.0, 10.0, 30.0], (m, 1))
    split = EffortSplit(g, d, qd, friction)
    u = fit.exit_points(split, np.array([4.0]))[:, 0]
    grid = np.linspace(0.0, 1.0, 20001)[1:]
    coulomb = 1.5 * (np.tanh(qd * grid / eps) if eps > 0 else np.sign(qd))
    values = g + coulomb + 2.0 * qd * grid + d * grid ** 2
    for i in range(m):
        over = np.flatnonzero(np.abs(values[i]) > 4.0)
        expected = 0.0 if abs(g[i, 0]) > 4.0 else (grid[over[0]] if over.size else math.inf)
        if math.isinf(expected):
            assert math.isinf(u[i]), f'entry {i}: exit {u[i]}, sampling finds none'
        else:
            assert expected - 5e-5 - 1e-12 <= u[i] <= expected + 1e-12, (i, u[i], expected)


def panda_case(eps, duration=0.5, payload=3.0):
    """Return (trajectory, split, limits) of a fast loaded Panda move that exceeds limits."""
    model = DynamicsModel.from_robot_name('panda')
    model.set_payload(payload, (0.0, 0.0, 0.1))
    dynamics = PathDynamics(model, Friction(PANDA_VISCOUS, PANDA_COULOMB, eps))
    traj = Trajectory(model.joint_names, *rest_to_rest(PANDA_A, PANDA_B, duration, 51))
    return traj, dynamics.split(traj), dynamics.effort_limits


@pytest.mark.parametrize('eps', [0.0, 0.2])
def test_time_scale_against_brute_force_on_the_panda(eps):
    """k is within 0.1 % above the searched value, never below, and fits from there on."""
    traj, split, limits = panda_case(eps)
    scale = fit.time_scale(split, limits)
    expected = brute_force_scale(split, limits)
    assert expected > 1.2, 'the case should need a stretch'
    assert expected <= scale.k <= expected * 1.001, (scale.k, expected)
    for k in np.linspace(scale.k, 3.0 * scale.k, 200):
        assert (fit.limit_ratios(split.efforts(k), limits) <= 1.0).all(), k
    # The deciding point exceeds just below k.
    ratios = fit.limit_ratios(split.efforts(scale.k / 1.002), limits)
    assert ratios[scale.point, scale.joint] > 1.0


@pytest.mark.parametrize('eps', [0.0, 0.2])
def test_random_limits_against_brute_force(eps):
    """Random tight limits on random smooth moves: k agrees with the search."""
    rng = np.random.default_rng(11)
    model = DynamicsModel.from_robot_name('panda')
    dynamics = PathDynamics(model, Friction(rng.uniform(0, 5, 7), rng.uniform(0, 3, 7), eps))
    lower, upper = model.position_limits
    for _ in range(4):
        qa, qb = rng.uniform(0.6 * lower, 0.6 * upper), rng.uniform(0.6 * lower, 0.6 * upper)
        traj = Trajectory(model.joint_names, *rest_to_rest(qa, qb, 0.7, 25))
        split = dynamics.split(traj)
        static = np.abs(split.gravity) + dynamics.friction.coulomb
        limits = static.max(axis=0) * rng.uniform(1.05, 2.0, 7)
        expected = brute_force_scale(split, limits, 2000)
        k = fit.time_scale(split, limits).k
        assert expected <= k <= expected * 1.001, (k, expected)


def test_exactly_one_when_within():
    """A trajectory within the limits at every stretch has time_scale exactly 1."""
    traj, split, limits = panda_case(0.0, duration=4.0, payload=0.0)
    check = fit.check(traj, split, limits, 0.9)
    assert check.time_scale.k == 1.0 and check.level == fit.OK
    assert check.worst_ratio < 0.9


def test_inf_when_the_static_part_exceeds():
    """Gravity with a heavy payload over a limit: no stretch fits, time_scale is inf."""
    traj, split, limits = panda_case(0.0, duration=4.0, payload=40.0)
    check = fit.check(traj, split, limits, 0.9)
    assert math.isinf(check.time_scale.k) and check.level == fit.ERROR
    assert 'no uniform slow-down fits' in check.message
    assert check.values()[5] == ('time_scale', 'inf')


def hump_split():
    """One joint where viscous friction and B qdd + C qd pull opposite ways.

    f(u) = 1 + 3 u - 2.5 u^2 with limit 1.8: f(1) = 1.5 is within, but f exceeds 1.8 for
    u in (0.4, 0.8), so slowing down by 1.25 to 2.5 leaves the limits.
    """
    friction = Friction([3.0], [0.0])
    return EffortSplit(np.array([[1.0]]), np.array([[-2.5]]), np.array([[1.0]]), friction)


def test_slowing_down_can_exceed_a_trajectory_within_limits():
    """Within at k = 1 (level OK or WARN) yet time_scale is 1 / 0.4 = 2.5."""
    split = hump_split()
    traj = Trajectory(('j',), [0.0], [[0.0]], [[1.0]], [[0.0]])
    check = fit.check(traj, split, np.array([1.8]), 0.9)
    assert check.level == fit.OK and check.worst_ratio == pytest.approx(1.5 / 1.8)
    assert 2.5 <= check.time_scale.k <= 2.5 * (1 + 2 * fit.MARGIN)
    assert 'slowed down by less than' in check.message


def test_levels_and_worst():
    """OK / WARN / ERROR by the worst ratio, and where it is."""
    traj, split, limits = panda_case(0.0)
    efforts = split.efforts()
    ratios = np.abs(efforts) / limits
    i, j = np.unravel_index(np.argmax(ratios), ratios.shape)
    worst = ratios[i, j]
    check = fit.check(traj, split, limits, 0.9)
    assert check.level == fit.ERROR
    assert (check.worst_point, check.worst_joint) == (i, traj.joints[j])
    assert check.worst_ratio == pytest.approx(worst, rel=1e-12)
    assert check.worst_time == traj.t[i]
    relaxed = limits * worst / 0.95
    assert fit.check(traj, split, relaxed, 0.9).level == fit.WARN
    assert fit.check(traj, split, relaxed, 0.96).level == fit.OK
    assert fit.check(traj, split, limits * worst, 0.9).level == fit.WARN  # at the limit


def test_joints_without_limit_are_not_checked():
    """+inf limits (none, or 0 in the URDF) never decide the level or the worst joint."""
    traj, split, limits = panda_case(0.0)
    check = fit.check(traj, split, limits, 0.9)
    worst = traj.joints.index(check.worst_joint)
    unlimited = limits.copy()
    unlimited[worst] = np.inf
    other = fit.check(traj, split, unlimited, 0.9)
    assert other.worst_joint != check.worst_joint
    none = fit.check(traj, split, np.full(7, np.inf), 0.9)
    assert none.level == fit.OK and none.worst_joint == '' and none.time_scale.k == 1.0


def test_fitted_efforts_are_within():
    """The stretched efforts handed out are within every limit, at k or a hair above."""
    for eps in (0.0, 0.2):
        _, split, limits = panda_case(eps)
        k = fit.time_scale(split, limits).k
        stretch, efforts = fit.fitted_efforts(split, limits, k)
        assert k <= stretch <= k * (1 + 1e-5)
        assert (np.abs(efforts) <= limits).all()
