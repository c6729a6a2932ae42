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


"""The demos' and plots' motion: a smooth joint motion and a switched wrench.

Each joint follows a sum of sinusoids about the middle of its range,

    q_i(t) = c_i + sum_k a_ik sin(w_ik t + phi_ik),

with sum_k |a_ik| a fraction of the half range, so q stays strictly inside
the position limits at every t. qd and qdd are the analytic derivatives, so
a consumer that differentiates q sees exactly qd. The frequencies of the
joints are not multiples of each other, so the motion does not repeat
within a demo. A joint without limits (continuous) moves about 0.

:func:`wrench_is_on` and :data:`SAMPLE_WRENCH` give the external wrench the
demo switches on and off: the end effector pushing down on a surface.
"""

import numpy as np

#: h_e = [fx, fy, fz, mx, my, mz] the end effector exerts, in base axes [N, N·m]:
#: pressing down with 20 N, a little sideways, with a small twist.
SAMPLE_WRENCH = (5.0, 0.0, -20.0, 0.0, 0.0, 0.5)

#: Share of each joint's amplitude per sinusoid (they add up to 1).
COMPONENT_WEIGHTS = (0.6, 0.3, 0.1)


class SinusoidTrajectory:
    """q(t), qd(t), qdd(t) as sums of sinusoids strictly inside position limits.

    Args:
        lower: Lower position limit per joint [rad or m] (-inf if none).
        upper: Upper position limit per joint [rad or m] (+inf if none).
        fill: Largest excursion from the middle, as a fraction of the half
            range; must be in (0, 1) so the limits are never reached.
        max_amplitude: Cap on the excursion of any joint [rad or m], so a
            joint with a wide (or no) range does not swing too fast.
        frequency: Frequency of the slowest sinusoid [Hz].
    """

    def __init__(self, lower, upper, fill=0.6, max_amplitude=1.0, frequency=0.1):
        lower = np.array(lower, dtype=float).reshape(-1)
        upper = np.array(upper, dtype=float).reshape(-1)
        if lower.shape != upper.shape:
            raise ValueError(f'lower has {lower.size} limits, upper {upper.size}')
        if not 0.0 < fill < 1.0:
            raise ValueError(f'fill must be in (0, 1), got {fill}')
        n = lower.size
        finite = np.isfinite(lower) & np.isfinite(upper)
        half = np.where(finite, 0.5 * (np.where(finite, upper, 0) - np.where(finite, lower, 0)),
                        np.inf)
        half = np.maximum(half, 0.0)
        self.center = np.where(finite, 0.5 * (np.where(finite, upper, 0)
                                              + np.where(finite, lower, 0)), 0.0)
        self.lower = lower
        self.upper = upper
        self.amplitude = np.minimum(fill * half, max_amplitude)
        weights = np.asarray(COMPONENT_WEIGHTS)
        k = np.arange(weights.size)
        i = np.arange(n)[:, None]
        #: a_ik [rad], w_ik [rad/s], phi_ik [rad]; n x K.
        self.a = self.amplitude[:, None] * weights[None, :]
        self.w = 2.0 * np.pi * frequency * (k[None, :] + 1.0) * (1.0 + 0.11 * i)
        self.phi = 0.9 * i + 1.7 * k[None, :]

    @classmethod
    def from_model(cls, model, **options):
        """Build one inside a :class:`~manip_dynamics.core.model.DynamicsModel`'s limits."""
        lower, upper = model.position_limits
        return cls(lower, upper, **options)

    @property
    def n(self):
        """Number of joints."""
        return self.center.size

    def sample(self, t):
        """Return (q, qd, qdd) at time t [s].

        Args:
            t: A time [s] (arrays of shape (n,) are returned) or an array of
                N times (arrays of shape (N, n)).
        """
        t = np.asarray(t, dtype=float)
        phase = self.w * t[..., None, None] + self.phi
        s = np.sin(phase)
        c = np.cos(phase)
        q = self.center + (self.a * s).sum(axis=-1)
        qd = (self.a * self.w * c).sum(axis=-1)
        qdd = -(self.a * self.w ** 2 * s).sum(axis=-1)
        return q, qd, qdd


def wrench_is_on(t, on=2.0, off=2.0):
    """Say whether the switched sample wrench is applied at time t [s].

    It is on for ``on`` seconds, then off for ``off`` seconds, starting on at
    t = 0. ``off`` = 0 keeps it on; ``on`` = 0 keeps it off. Arrays of t give
    arrays of booleans.
    """
    t = np.asarray(t, dtype=float)
    if on <= 0.0:
        return np.zeros(t.shape, dtype=bool)
    if off <= 0.0:
        return np.ones(t.shape, dtype=bool)
    return np.mod(t, on + off) < on
