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

"""The URDF's effort limits in dynamics_node: load per sample, clamping, payload capacity.

:class:`TorqueLimits` (one per served model) holds the ``<limit effort>`` of the model's
joints (core :func:`~manip_dynamics.core.limits.effort_limits`: +inf where the URDF gives
none) and, per sample:

* :meth:`TorqueLimits.check` writes |tau| / limit of the sample's modelled torques into a
  preallocated buffer (what /diagnostics reports for the latest sample) and names the
  most loaded joint when it is over its limit (the node then warns, throttled);
* :meth:`TorqueLimits.clamp` clamps ``~/effort_command`` to the limits (with
  ``command_clamp_to_limits``) and counts the clamped samples;
* :meth:`TorqueLimits.status` is the ``<node>: effort limits`` status of /diagnostics.

:func:`capacity_output` builds ``~/payload_capacity`` (std_msgs/Float64) for the outputs
table: the largest extra point mass at the end-effector origin that the joints hold
statically at the sample's pose, from the planned g (with the configured payload) and J.
"""

import math
from typing import TYPE_CHECKING
from typing import Union

from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
import numpy as np
from numpy.typing import NDArray
from std_msgs.msg import Float64

from manip_dynamics.core.limits import capacity_from_terms
from manip_dynamics.core.limits import effort_limits
from manip_dynamics.core.model import DynamicsModel
from manip_dynamics.core.terms import DynamicsTerms

if TYPE_CHECKING:
    from manip_dynamics.node.messages import Built
    from manip_dynamics.node.outputs import Sample
    from manip_dynamics.node.served_model import ServedModel


class TorqueLimits:
    """The effort limits of one served model, and what the samples did with them.

    Args:
        model: The :class:`~manip_dynamics.core.model.DynamicsModel`.
        command_index: Model indices of ~/effort_command's joints, in its order.

    Attributes:
        names: Joint names (model order).
        limits: Effort limits [N·m or N] in model order; +inf where none.
        limited: Whether any joint has a finite limit (if not, nothing is checked).
        ratio: |tau| / limit of the latest checked sample (0 where no limit).
        sampled: Whether a sample was checked yet.
        over_samples: Samples whose modelled tau exceeded a limit, since the model loaded.
        clamped_samples: ~/effort_command samples clamped, since the model loaded.
    """

    def __init__(self, model: DynamicsModel, command_index: NDArray[np.intp]) -> None:
        self.names = tuple(model.joint_names)
        self.limits = effort_limits(model)
        finite = np.isfinite(self.limits)
        self.limited = bool(finite.any())
        self._inverse = np.zeros(model.n)
        self._inverse[finite] = 1.0 / self.limits[finite]
        self._command_upper = self.limits[command_index]
        self._command_lower = -self._command_upper
        self.ratio = np.zeros(model.n)
        self.sampled = False
        self.over_samples = 0
        self.clamped_samples = 0
        self._over_in_period = 0
        self._clamped_in_period = 0

    def check(self, tau: NDArray[np.float64]) -> int:
        """Record |tau| / limit of a sample; return the joint over its limit, or -1.

        Args:
            tau: The sample's modelled joint torques [N·m or N], model order.

        Returns:
            The index of the most loaded joint when its ratio exceeds 1, else -1.
        """
        if not self.limited:
            return -1
        ratio = self.ratio
        np.abs(tau, out=ratio)
        ratio *= self._inverse
        self.sampled = True
        worst = int(ratio.argmax())
        if ratio[worst] <= 1.0:
            return -1
        self.over_samples += 1
        self._over_in_period += 1
        return worst

    def over_text(self, joint: int, tau: NDArray[np.float64]) -> str:
        """Return the warning for a sample whose joint ``joint`` (index) is over its limit."""
        return (f'modelled torque over the URDF effort limit: {self.names[joint]} |tau| '
                f'{abs(float(tau[joint])):.4g} > {self.limits[joint]:.4g} (ratio '
                f'{self.ratio[joint]:.3f}; samples over a limit so far: {self.over_samples})')

    def clamp(self, command: NDArray[np.float64]) -> bool:
        """Clamp a command (command_joints order) to the limits in place.

        Returns:
            Whether any entry was clamped (the sample is then counted).
        """
        upper = self._command_upper
        if (command <= upper).all() and (command >= self._command_lower).all():
            return False
        np.clip(command, self._command_lower, upper, out=command)
        self.clamped_samples += 1
        self._clamped_in_period += 1
        return True

    def status(self, name: str, clamp: bool) -> DiagnosticStatus:
        """Return the ``<name>: effort limits`` DiagnosticStatus and start a new period.

        Args:
            name: The node's fully qualified name.
            clamp: The current command_clamp_to_limits.
        """
        status = DiagnosticStatus(name=f'{name}: effort limits', hardware_id=name)
        values: dict[str, object] = {}
        for joint, limit in zip(self.names, self.limits):
            values[f'effort_limit.{joint}'] = f'{limit:.6g}' if math.isfinite(limit) else 'none'
        for joint, ratio in zip(self.names, self.ratio):
            values[f'limit_ratio.{joint}'] = f'{ratio:.6g}' if self.sampled else ''
        values.update({'samples_over_limit': self.over_samples,
                       'samples_over_limit_in_period': self._over_in_period,
                       'clamp_to_limits': clamp, 'clamped_samples': self.clamped_samples,
                       'clamped_samples_in_period': self._clamped_in_period})
        if not self.limited:
            status.level, status.message = DiagnosticStatus.OK, 'no effort limits in the URDF'
        elif self._over_in_period:
            status.level = DiagnosticStatus.WARN
            status.message = (f'modelled torque over an effort limit in '
                              f'{self._over_in_period} samples of this period')
        elif not self.sampled:
            status.level, status.message = DiagnosticStatus.OK, 'no state yet'
        else:
            worst = int(self.ratio.argmax())
            status.level = DiagnosticStatus.OK
            status.message = (f'within the effort limits (most loaded: {self.names[worst]} '
                              f'at {self.ratio[worst]:.3f})')
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        self._over_in_period = 0
        self._clamped_in_period = 0
        return status


def capacity_output(served: 'ServedModel') -> 'Built':
    """Build ~/payload_capacity for one served model: (message, fill); needs g and J."""
    msg = Float64()
    model = served.model
    limits = served.limits.limits

    def fill(terms: DynamicsTerms, sample: 'Sample') -> Union[bool, str]:
        assert terms.J is not None  # planned: the output needs 'J'
        capacity = float(np.min(capacity_from_terms(terms.g, terms.J, model.gravity, limits)))
        if not math.isfinite(capacity):
            return ('~/payload_capacity not published: no joint with an effort limit is '
                    'loaded by a mass at the end effector at this pose')
        msg.data = capacity
        return True
    return msg, fill
