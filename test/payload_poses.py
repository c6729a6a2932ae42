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

"""A simulated Panda carrying a payload, held still in several poses, as joint_states.

The "robot" is Pinocchio alone (no manip_dynamics): the example-robot-data Panda URDF
with the payload welded to panda_hand (test/checks.py welded_urdf), whose inverse
dynamics give the measured efforts. Between poses the arm moves on a smooth
(cosine) path with its exact velocities, accelerations and torques; in a pose it
stands still with sensor noise on q, qd and the efforts (seeded).
"""

import numpy as np
import pinocchio as pin

from checks import PANDA_ARM
from checks import reference_model_from_urdf
from checks import welded_urdf
from manip_dynamics.core.robot_model import urdf_from_file
from manip_dynamics.core.robot_model import urdf_path_from_robot_name

PANDA = list(PANDA_ARM)
#: Six poses whose hand orientations differ (gravity seen from the hand turns by > 20 deg).
SIX_POSES = np.array([
    [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8],
    [0.0, -0.3, 0.0, -2.0, 1.2, 1.8, 0.8],
    [0.0, -0.3, 0.0, -2.0, -1.2, 1.5, -0.5],
    [0.5, 0.2, 0.0, -1.5, 0.0, 0.8, 1.5],
    [0.0, -0.3, 0.0, -2.2, 0.6, 2.8, 0.0],
    [-0.4, 0.0, 0.3, -1.8, -0.8, 2.2, 2.2],
])
#: Poses that differ by joint 1 only: rotations about the vertical, one orientation.
ABOUT_VERTICAL = np.array([SIX_POSES[0] + [a, 0, 0, 0, 0, 0, 0] for a in (0.0, 0.8, -0.8)])


class PayloadArm:
    """The Panda with a payload welded to panda_hand, by Pinocchio alone.

    Args:
        mass, com, inertia: The payload (panda_hand frame) [kg, m, kg·m²].
        seed: Seed of the sensor noise.
        tau_noise, qd_noise, q_noise: Standard deviations of the noise [N·m, rad/s, rad].
    """

    def __init__(self, mass, com, inertia, seed=0, tau_noise=0.1, qd_noise=2e-3,
                 q_noise=1e-5):
        urdf = urdf_from_file(urdf_path_from_robot_name('panda'))
        self.model = reference_model_from_urdf(
            welded_urdf(urdf, 'panda_hand', mass, com, inertia), PANDA)
        self.data = self.model.createData()
        self.rng = np.random.default_rng(seed)
        self.tau_noise, self.qd_noise, self.q_noise = tau_noise, qd_noise, q_noise

    def torques(self, q, qd, qdd):
        """Inverse dynamics of the arm with its payload [N·m]."""
        return pin.rnea(self.model, self.data, q, qd, qdd).copy()

    def hold(self, q, duration, rate, t0):
        """Yield (t, q, qd, tau) of the arm standing still at q, with noise."""
        n = len(q)
        for k in range(int(round(duration * rate))):
            qm = q + self.rng.normal(0.0, self.q_noise, n)
            qd = self.rng.normal(0.0, self.qd_noise, n)
            tau = self.torques(q, np.zeros(n), np.zeros(n)) + \
                self.rng.normal(0.0, self.tau_noise, n)
            yield t0 + k / rate, qm, qd, tau

    def move(self, q0, q1, duration, rate, t0):
        """Yield (t, q, qd, tau) along a cosine path from q0 to q1 (exact dynamics)."""
        steps = int(round(duration * rate))
        for k in range(steps):
            s = k / steps
            w = np.pi / duration
            q = q0 + (q1 - q0) * 0.5 * (1.0 - np.cos(np.pi * s))
            qd = (q1 - q0) * 0.5 * w * np.sin(np.pi * s)
            qdd = (q1 - q0) * 0.5 * w * w * np.cos(np.pi * s)
            yield t0 + k / rate, q, qd, self.torques(q, qd, qdd)

    def tour(self, poses, hold=1.5, move=0.6, rate=200.0, t0=100.0):
        """Yield the samples of holding each pose in turn, moving between them."""
        t = t0
        previous = None
        for q in poses:
            q = np.asarray(q, dtype=float)
            if previous is not None:
                yield from self.move(previous, q, move, rate, t)
                t += move
            yield from self.hold(q, hold, rate, t)
            t += hold
            previous = q


def messages(samples, efforts=True):
    """Turn (t, q, qd, tau) samples into JointState messages stamped t."""
    from ros_harness import joint_state  # ROS only here: the core tests use the samples

    for t, q, qd, tau in samples:
        yield joint_state(PANDA, q, qd, tau if efforts else None,
                          stamp=divmod(int(round(t * 1e9)), 10 ** 9))
