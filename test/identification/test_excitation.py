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


"""Excitation trajectories: at rest at both ends, within the limits, and their files."""

import numpy as np
import pytest
import yaml

from checks import assert_allclose
from identification_data import motion
from identification_data import PANDA
from manip_dynamics.identification import excitation
from manip_dynamics.identification.base import base_parameters
from manip_dynamics.identification.errors import IdentificationError
from manip_dynamics.identification.pipeline import regressor_of
from manip_dynamics.node.config import load_config


def test_fourier_series_starts_and_ends_at_rest():
    """q(0) = q(T) = q0, qd = qdd = 0 there; qd and qdd are q's derivatives."""
    trajectory = motion()
    for t in (0.0, trajectory.duration, -1.0, trajectory.duration + 3.0):
        q, qd, qdd = trajectory.sample(t)
        assert_allclose(q, trajectory.q0, 1e-12, f'q at {t}')
        assert_allclose(np.concatenate([qd, qdd]), np.zeros(14), 1e-12, f'rest at {t}')
    t = np.linspace(1.0, 9.0, 50)
    h = 1e-5
    q1, qd1, _ = trajectory.sample(t + h)
    q0, qd0, _ = trajectory.sample(t - h)
    _, qd, qdd = trajectory.sample(t)
    assert_allclose((q1 - q0) / (2 * h), qd, 1e-7, 'qd = dq/dt')
    assert_allclose((qd1 - qd0) / (2 * h), qdd, 1e-6, 'qdd = dqd/dt')


@pytest.fixture(scope='module')
def panda():
    config = load_config([PANDA])
    regressor = regressor_of(config)
    return config, regressor, base_parameters(regressor)


def test_optimised_excitation_is_within_the_limits(panda):
    """The result passes the dense check, and its condition number is small."""
    config, regressor, base = panda
    limits = excitation.limits_of(config.model, max_acceleration=[2.0])
    q0 = 0.5 * (limits.lower + limits.upper)
    found = excitation.optimise(config.model, config.friction, regressor, base, q0, limits,
                                20.0, iterations=0)
    trajectory = found.trajectory
    assert trajectory.periods == 2 and trajectory.duration == 20.0
    assert not excitation.check(config.model, config.friction, trajectory, limits)
    assert found.condition < 100.0
    t = np.linspace(0.0, 10.0, 2001)
    _, qd, qdd = trajectory.sample(t)
    assert np.abs(qdd).max() <= 2.0 + 1e-9 and np.all(np.abs(qd) <= limits.velocity + 1e-9)
    with pytest.raises(IdentificationError, match='outside the position limits'):
        excitation.optimise(config.model, config.friction, regressor, base, limits.upper + 0.1,
                            limits, 20.0, iterations=0)


def test_trajectory_file_round_trip(tmp_path):
    """The JointTrajectory YAML plays back as the series (quintic pieces)."""
    trajectory = motion()
    joints = [f'panda_joint{i}' for i in range(1, 8)]
    path = tmp_path / 'excitation.yaml'
    path.write_text(excitation.trajectory_yaml(joints, trajectory, 10.0, 'a comment'))
    data = yaml.safe_load(path.read_text())
    assert data['joint_names'] == joints and len(data['points']) == 301
    played = excitation.read_trajectory(str(path), joints[::-1])
    t = np.linspace(0.0, trajectory.duration, 777)
    for got, want, atol in zip(played.sample(t), trajectory.sample(t), (1e-6, 1e-4, 1e-2)):
        assert_allclose(got[:, ::-1], want, atol, 'played vs series')
    with pytest.raises(IdentificationError, match='no values for joints'):
        excitation.read_trajectory(str(path), ['elbow'])


def fill(msg, values):
    """Set a ROS message's fields from a YAML mapping, as ros2 topic pub does.

    Unknown fields raise AttributeError, wrong types the message's own setters' errors.
    """
    for name, value in values.items():
        if not hasattr(msg, name):
            raise AttributeError(f'{type(msg).__name__} has no field {name}')
        current = getattr(msg, name)
        if isinstance(value, dict):
            fill(current, value)
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            item = msg.get_fields_and_field_types()[name][len('sequence<'):-1]
            package, kind = item.split('/')
            module = __import__(f'{package}.msg', fromlist=[kind])
            items = []
            for entry in value:
                items.append(getattr(module, kind)())
                fill(items[-1], entry)
            setattr(msg, name, items)
        else:
            setattr(msg, name, value)


def test_file_is_a_joint_trajectory_message():
    """The YAML fills a trajectory_msgs/JointTrajectory field by field."""
    from trajectory_msgs.msg import JointTrajectory

    trajectory = motion()
    text = excitation.trajectory_yaml([f'panda_joint{i}' for i in range(1, 8)], trajectory,
                                      5.0)
    msg = JointTrajectory()
    fill(msg, yaml.safe_load(text))
    assert len(msg.points) == 151 and msg.joint_names[0] == 'panda_joint1'
    last = msg.points[-1]
    assert (last.time_from_start.sec, last.time_from_start.nanosec) == (30, 0)
    assert_allclose(np.array(last.positions), trajectory.q0, 1e-6, 'ends at q0')
    with pytest.raises(AttributeError):
        fill(JointTrajectory(), {'joint_name': []})
