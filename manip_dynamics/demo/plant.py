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

"""The demo's stand-in for a real arm's joint torques: the node's own model and a push.

:class:`DemoEfforts` builds the model a dynamics_node serves from the node's parameter
file (source, joints, locked joints, end effector, armature, gravity, payload,
friction) and returns, for a sample of the demo trajectory, the torques the motors
of such an arm would measure (with ``simulated``, those of an arm that differs from the
file's, with sensor noise: :mod:`manip_dynamics.demo.simulated_arm`, the plant of
``make identify``):

    tau_meas = B(q) qdd + C(q, qd) qd + F_v qd + F_s sign(qd) + g(q)
               + J^T(q) h_known + J^T(q) h_push

with ``h_known`` the wrench the demo also announces on ``~/external_wrench`` (the node
models it), and ``h_push`` a push it does not announce: the hand pressing down on a
table with ``push`` newtons (``h_push = [0, 0, -push, 0, 0, 0]`` in base axes, what the
end effector exerts, as for every wrench here) in the middle half of each of the known
wrench's off phases. The node's external-torque estimate then shows the push (and
nothing else), and ``~/contact`` rises with it when the config sets thresholds.
"""

from typing import Optional

import numpy as np

from manip_dynamics.demo.simulated_arm import SimulatedArm
from manip_dynamics.node.config import DEFAULT_FQN
from manip_dynamics.node.config import load_config

#: Default force of the unannounced push [N] (the hand pressing down on a table).
DEFAULT_PUSH = 15.0


def push_is_on(t, on=2.0, off=2.0):
    """Say whether the unannounced push acts at time t [s]: the middle of each off phase.

    The known wrench is on for ``on`` seconds, then off for ``off`` seconds (see
    :func:`~manip_dynamics.tools.demo_motion.wrench_is_on`); the push acts from a quarter
    to three quarters of every off phase, so it never overlaps the known wrench.
    """
    if off <= 0.0:
        return False
    phase = float(np.mod(t, on + off)) - on
    return 0.25 * off <= phase < 0.75 * off


class DemoEfforts:
    """The joint torques an arm with the node's model would measure (see the module doc).

    Args:
        config: dynamics_node's params file, or a list of them (applied in order).
        push: Force of the unannounced push [N] (0: none).
        wrench_on: Seconds the known wrench is on per cycle [s].
        wrench_off: Seconds it is off [s].
        fqn: The name of the node the file configures (its sections are matched
            against it, as rcl matches them).
        simulated: With a seed, the arm is not the file's model but the
            :class:`~manip_dynamics.demo.simulated_arm.SimulatedArm` of that seed (other
            inertials, unknown friction, sensor noise on every measured value).

    Raises:
        ConfigurationError: the file does not configure a model the demo can serve.
    """

    def __init__(self, config, push=DEFAULT_PUSH, wrench_on=2.0, wrench_off=2.0,
                 fqn=DEFAULT_FQN, simulated: Optional[int] = None):
        files = [config] if isinstance(config, str) else list(config)
        self.arm = None
        if simulated is None:
            loaded = load_config(files, fqn)
            self.model = loaded.model
            self.friction = loaded.friction
        else:
            self.arm = SimulatedArm(files, seed=simulated, fqn=fqn)
            self.model = self.arm.model
            self.friction = self.arm.friction
            self._rng = np.random.default_rng([simulated, 11])
        self.push = float(push)
        self.cycle = (float(wrench_on), float(wrench_off))
        self._h_push = np.array([0.0, 0.0, -self.push, 0.0, 0.0, 0.0])

    def pushing(self, t):
        """Say whether the unannounced push acts at trajectory time t [s]."""
        return self.push > 0.0 and push_is_on(t, *self.cycle)

    def effort(self, t, q, qd, qdd, h_known=None):
        """Return tau_meas [N·m or N] at trajectory time t [s] (see the module doc).

        Args:
            t: Trajectory time [s] (decides the push).
            q, qd, qdd: The sample's joint positions, velocities, accelerations.
            h_known: The announced wrench in base axes, or None while it is off.
        """
        tau = self.model.compute(q, qd, qdd, h_e=h_known, friction=self.friction).tau
        if self.pushing(t):
            tau = tau + self.model.jacobian(q).T @ self._h_push
        return tau

    def measure(self, q, qd, tau):
        """Return (q, qd, tau) as the arm's sensors report them (noisy for a simulated arm)."""
        if self.arm is None:
            return q, qd, tau
        return self.arm.measure(q, qd, tau, self._rng)
