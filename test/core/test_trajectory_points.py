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

"""Trajectory points: reordering to the model's joints, every refused input, the stretch."""

import numpy as np
import pytest

from checks import assert_allclose
from manip_dynamics.core.trajectory.points import from_points
from manip_dynamics.core.trajectory.points import TrajectoryError

JOINTS = ('j1', 'j2', 'j3')
#: The planner's order: shuffled, with a gripper joint the model does not serve.
NAMES = ['j3', 'gripper', 'j1', 'j2']


def arrays(count=4, width=4):
    """Return per-point positions, velocities, accelerations and times (distinct values)."""
    base = np.arange(count * width, dtype=float).reshape(count, width)
    return base, base + 100.0, base + 200.0, np.arange(count) * 0.5


def test_reordered_to_the_model_and_extra_joints_ignored():
    """Columns follow the model's joints; the gripper's values (even NaN) are not read."""
    q, qd, qdd, t = arrays()
    q[:, 1] = np.nan
    traj = from_points(JOINTS, NAMES, q.tolist(), qd.tolist(), qdd.tolist(), t)
    order = [2, 3, 0]
    assert traj.joints == JOINTS
    assert_allclose(traj.q, q[:, order], 0.0, 'q')
    assert_allclose(traj.qd, qd[:, order], 0.0, 'qd')
    assert_allclose(traj.qdd, qdd[:, order], 0.0, 'qdd')
    assert_allclose(traj.t, t, 0.0, 't')
    assert traj.points == 4 and traj.duration == 1.5


def test_arrays_and_lists_give_the_same_trajectory():
    """An (N, m) array per field is read like a list of per-point lists."""
    q, qd, qdd, t = arrays()
    a = from_points(JOINTS, NAMES, q, qd, qdd, t)
    b = from_points(JOINTS, NAMES, q.tolist(), qd.tolist(), qdd.tolist(), list(t))
    for name in ('t', 'q', 'qd', 'qdd'):
        assert np.array_equal(getattr(a, name), getattr(b, name))


def refusal(**changes):
    """Return the TrajectoryError for the default input with some fields replaced."""
    q, qd, qdd, t = arrays()
    given = {'names': list(NAMES), 'positions': q.tolist(), 'velocities': qd.tolist(),
             'accelerations': qdd.tolist(), 'times': t}
    given.update(changes)
    with pytest.raises(TrajectoryError) as info:
        from_points(JOINTS, given['names'], given['positions'], given['velocities'],
                    given['accelerations'], given['times'])
    return info.value


def test_no_points():
    """A trajectory without points is refused."""
    err = refusal(positions=[], velocities=[], accelerations=[], times=[])
    assert 'no points' in str(err)


def test_a_missing_model_joint_is_named():
    """Every model joint must be in joint_names."""
    q, qd, qdd, t = arrays(width=3)
    err = refusal(names=['j3', 'gripper', 'j1'], positions=q.tolist(), velocities=qd.tolist(),
                  accelerations=qdd.tolist())
    assert err.joint == 'j2' and "'j2' is missing" in str(err)


def test_a_duplicate_name_is_named():
    """A name given twice is refused, even a name the model does not serve."""
    err = refusal(names=['j3', 'j1', 'j1', 'j2'])
    assert err.joint == 'j1' and 'twice' in str(err)
    err = refusal(names=['gripper', 'j1', 'gripper', 'j2'])
    assert err.joint == 'gripper'


@pytest.mark.parametrize('field', ['positions', 'velocities', 'accelerations'])
def test_wrong_length_names_the_point(field):
    """A point whose array is not one value per name is refused with its index."""
    q, qd, qdd, t = arrays()
    values = {'positions': q, 'velocities': qd, 'accelerations': qdd}[field].tolist()
    values[2] = values[2][:3]
    err = refusal(**{field: values})
    assert err.point == 2 and f'point 2: {field} has 3 entries for 4' in str(err)
    values[2] = []
    assert refusal(**{field: values}).point == 2


@pytest.mark.parametrize('field', ['positions', 'velocities', 'accelerations'])
@pytest.mark.parametrize('bad', [np.nan, np.inf, -np.inf])
def test_non_finite_names_point_and_joint(field, bad):
    """A NaN or Inf of a served joint is refused with its point and joint."""
    q, qd, qdd, t = arrays()
    values = {'positions': q, 'velocities': qd, 'accelerations': qdd}[field].copy()
    values[3, 2] = bad  # NAMES[2] is j1
    err = refusal(**{field: values.tolist()})
    assert (err.point, err.joint) == (3, 'j1')
    assert f"point 3: {field} of 'j1' is not finite" in str(err)


@pytest.mark.parametrize('times, point', [([0.0, 0.5, 0.5, 1.0], 2),
                                          ([0.0, 0.5, 1.0, 0.9], 3),
                                          ([1.0, 0.0, 2.0, 3.0], 1)])
def test_times_must_strictly_increase(times, point):
    """Equal or decreasing time_from_start is refused at the later point."""
    err = refusal(times=times)
    assert err.point == point and f'point {point}: time_from_start' in str(err)


def test_a_single_point_is_a_trajectory():
    """One point has nothing to increase against: it is served."""
    q, qd, qdd, _ = arrays(count=1)
    traj = from_points(JOINTS, NAMES, q, qd, qdd, [0.25])
    assert traj.points == 1 and traj.duration == 0.0


def test_stretch():
    """Stretching by k multiplies times by k, divides qd by k and qdd by k^2."""
    q, qd, qdd, t = arrays()
    traj = from_points(JOINTS, NAMES, q, qd, qdd, t)
    slow = traj.stretched(2.5)
    assert_allclose(slow.t, traj.t * 2.5, 1e-15, 't')
    assert_allclose(slow.q, traj.q, 0.0, 'q')
    assert_allclose(slow.qd, traj.qd / 2.5, 1e-13, 'qd')
    assert_allclose(slow.qdd, traj.qdd / 6.25, 1e-13, 'qdd')
    with pytest.raises(TrajectoryError):
        traj.stretched(0.0)
    assert not slow.q.flags.writeable
