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

"""Planned trajectories for the tests: rest-to-rest moves as a planner samples them.

Each joint follows q_a + (q_b - q_a) h(t / T) with the quintic h(s) = 10 s^3 - 15 s^4 +
6 s^5 (rest, zero acceleration, at both ends), sampled at N points with its exact
velocities and accelerations: what a MoveIt plan with a smooth time law looks like.
"""

import numpy as np

#: The friction of config/demo_panda.yaml (F_v [N·m·s/rad], F_s [N·m]).
PANDA_VISCOUS = (0.2, 0.2, 0.2, 0.2, 0.1, 0.1, 0.1)
PANDA_COULOMB = (0.27, 0.44, 0.32, 0.64, 0.42, 0.15, 0.28)
#: Two Panda poses far apart (a large move of the shoulder and elbow).
PANDA_A = np.array([0.0, -0.6, 0.0, -2.4, 0.0, 1.9, 0.8])
PANDA_B = np.array([1.2, 0.9, -0.6, -0.9, 0.7, 1.2, -0.4])


def rest_to_rest(qa, qb, duration, count):
    """Return (t, q, qd, qdd) of a quintic rest-to-rest move sampled at ``count`` points.

    Args:
        qa, qb: Start and goal positions [rad], one per joint.
        duration: Time of the move [s].
        count: Number of points (first at t = 0, last at t = duration).
    """
    qa = np.asarray(qa, dtype=float)
    d = np.asarray(qb, dtype=float) - qa
    t = np.linspace(0.0, duration, count)
    s = t / duration
    h = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    hd = (30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / duration
    hdd = (60 * s - 180 * s ** 2 + 120 * s ** 3) / duration ** 2
    return t, qa + h[:, None] * d, hd[:, None] * d, hdd[:, None] * d
