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


"""Joint accelerations from velocities: stamped differentiation and a low-pass.

For ``acceleration_source: differentiate``, qdd is estimated from
successive joint velocities and their header stamps, then smoothed by a
first-order low-pass filter of cutoff ``f_c`` [Hz]:

    raw_k = (qd_k - qd_{k-1}) / dt_k
    qdd_k = qdd_{k-1} + alpha_k (raw_k - qdd_{k-1}),  alpha_k = dt_k / (dt_k + 1 / (2 pi f_c))

The first sample, and any sample whose stamp does not increase, gives
qdd = 0 and restarts the estimate from that sample.
"""

import math
from typing import Optional

import numpy as np
from numpy.typing import NDArray

from manip_dynamics.core.values import number


class VelocityDifferentiator:
    """Low-pass filtered derivative of joint velocities over header stamps.

    Args:
        n: Number of joints.
        cutoff_hz: Low-pass cutoff frequency f_c [Hz], > 0.
    """

    def __init__(self, n: int, cutoff_hz: float) -> None:
        self.n = n
        self.set_cutoff(cutoff_hz)
        self.reset()

    def set_cutoff(self, cutoff_hz: float) -> None:
        """Change the cutoff [Hz] without losing the filter state."""
        cutoff = number('cutoff_hz', cutoff_hz, 'must be a finite frequency > 0 [Hz]',
                        lambda x: x > 0.0)
        self.cutoff_hz = cutoff
        self._tau = 1.0 / (2.0 * math.pi * cutoff)

    def reset(self) -> None:
        """Forget the history: the next sample gives qdd = 0."""
        self._t: Optional[float] = None
        self._qd: Optional[NDArray[np.float64]] = None
        self._qdd = np.zeros(self.n)

    def update(self, t: float, qd: NDArray[np.float64]) -> NDArray[np.float64]:
        """Feed the velocity qd [rad/s] stamped t [s]; return the filtered qdd (a copy)."""
        if self._t is None or self._qd is None or not t > self._t:
            self._t = t
            self._qd = np.array(qd, dtype=float)
            self._qdd = np.zeros(self.n)
            return self._qdd.copy()
        dt = t - self._t
        alpha = dt / (dt + self._tau)
        raw = (qd - self._qd) / dt
        self._qdd += alpha * (raw - self._qdd)
        self._t = t
        self._qd = np.array(qd, dtype=float)
        return self._qdd.copy()
