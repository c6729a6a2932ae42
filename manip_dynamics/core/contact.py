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


"""Contact detection on the estimated external torques, with hysteresis.

A contact starts when any |tau_ext,i| exceeds its threshold (or the norm of
the estimated force exceeds the force threshold, when one is set and a force
is given), and ends only when EVERY |tau_ext,i| is below release_ratio times
its threshold (and the force below release_ratio times the force
threshold). The band between the two levels keeps a noisy estimate near a
threshold from toggling the flag (chatter).

A threshold of 0 switches that joint off; all torque thresholds 0 and no
force threshold switch the detector off (it then never reports contact).
"""

import math
from typing import Optional
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray

from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import NonFiniteError
from manip_dynamics.core.friction import as_coefficients
from manip_dynamics.core.values import number


class ContactDetector:
    """Hysteresis on |tau_ext| per joint and, optionally, on the estimated force norm.

    Args:
        thresholds: Onset level per joint [N·m or N]; 0 switches a joint off.
        release_ratio: In (0, 1]: contact ends when every |tau_ext,i| is below
            release_ratio * threshold_i (1: no hysteresis band).
        force_threshold: Onset level of the estimated force norm [N]; 0: off.
        names: Joint names, for ``onset_joint_names`` and error messages.

    Attributes:
        in_contact: The state after the last update.
        rising_edge: True when the last update started a contact.
        falling_edge: True when the last update ended one.
        onset_joints: Indices of the joints over threshold at the last onset.
        onset_force: Whether the force norm was over its threshold at the last onset.
        onset_count: Number of onsets since construction (:meth:`reset` keeps it).
        last_onset: Stamp of the last onset [s] (None if never, or if no stamp was given).
        last_release: Stamp of the last release [s] (None likewise).

    Raises:
        DynamicsError: a threshold negative or not finite, release_ratio outside
            (0, 1], a negative or non-finite force threshold.
    """

    n: int
    thresholds: NDArray[np.float64]
    release_ratio: float
    force_threshold: float
    in_contact: bool
    rising_edge: bool
    falling_edge: bool
    onset_joints: tuple[int, ...]
    onset_force: bool

    def __init__(self, thresholds: ArrayLike, release_ratio: float = 0.5,
                 force_threshold: float = 0.0, names: Optional[Sequence[str]] = None) -> None:
        self.names = tuple(names) if names is not None else None
        self.configure(thresholds, release_ratio, force_threshold)
        self.onset_count = 0
        self.last_onset: Optional[float] = None
        self.last_release: Optional[float] = None
        self.reset()

    def configure(self, thresholds: ArrayLike, release_ratio: float = 0.5,
                  force_threshold: float = 0.0) -> None:
        """Set all levels at once (checked first: on error nothing changes); keeps the state.

        Args:
            thresholds, release_ratio, force_threshold: As for the constructor.
        """
        if hasattr(self, 'n'):
            size = self.n
        else:
            size = np.size(thresholds) if self.names is None else len(self.names)
        onset = as_coefficients('contact.torque_thresholds', thresholds, size, self.names)
        ratio = number('contact.release_ratio', release_ratio, 'must be in (0, 1]',
                       lambda x: 0.0 < x <= 1.0)
        force = number('contact.force_threshold', force_threshold,
                       'must be finite and >= 0 [N] (0: off)', lambda x: x >= 0.0)
        self.n = onset.size
        self.thresholds = onset
        self.release_ratio = ratio
        self.force_threshold = force
        if force == 0.0:
            self._force_high = False
        self._on = onset > 0.0
        self._onset = np.where(self._on, onset, np.inf)
        self._release = np.where(self._on, ratio * onset, np.inf)
        self._abs = np.empty(self.n)
        self.thresholds.flags.writeable = False

    @property
    def enabled(self) -> bool:
        """False when every threshold is 0: the detector never reports contact."""
        return bool(self._on.any()) or self.force_threshold > 0.0

    @property
    def onset_joint_names(self) -> tuple[str, ...]:
        """Names (or indices as strings, without names) of ``onset_joints``."""
        if self.names is None:
            return tuple(str(i) for i in self.onset_joints)
        return tuple(self.names[i] for i in self.onset_joints)

    def reset(self) -> None:
        """Leave contact without a release edge (e.g. after a tare); keeps the count."""
        self.in_contact = False
        self.rising_edge = False
        self.falling_edge = False
        self.onset_joints = ()
        self.onset_force = False
        self._force_high = False

    def update(self, tau_ext: NDArray[np.float64], force: Optional[ArrayLike] = None,
               t: Optional[float] = None) -> bool:
        """Feed one estimate; return whether the robot is in contact after it.

        Args:
            tau_ext: Estimated external torques [N·m], shape (n,).
            force: The estimated force [N] (a 3-vector or its norm), or None when
                no trustworthy wrench estimate exists for this sample: the force
                then starts no contact and the last known force level holds for
                the release (so a wrench estimate that comes and goes does not
                toggle the flag).
            t: The sample's stamp [s], recorded as ``last_onset`` / ``last_release``.

        Raises:
            DimensionError: tau_ext of the wrong length.
            NonFiniteError: a NaN or Inf tau_ext or force (the state is then unchanged).
        """
        if np.shape(tau_ext) != (self.n,):
            raise DimensionError('tau_ext', np.shape(tau_ext), (self.n,))
        a = np.abs(tau_ext, out=self._abs)
        # The largest |tau_ext,i| is finite exactly when every entry is (NaN propagates);
        # a sum would overflow for finite entries near the largest double.
        if not math.isfinite(float(a.max())):
            raise NonFiniteError('tau_ext', int(np.flatnonzero(~np.isfinite(a))[0]),
                                 self.names)
        f = None
        if force is not None and self.force_threshold > 0.0:
            f = float(np.linalg.norm(force))
            if not math.isfinite(f):
                raise NonFiniteError('force (estimated force)')
            self._force_high = f >= self.release_ratio * self.force_threshold
        self.rising_edge = False
        self.falling_edge = False
        if not self.in_contact:
            over = np.flatnonzero(a > self._onset)
            force_over = f is not None and f > self.force_threshold
            if over.size or force_over:
                self.in_contact = True
                self.rising_edge = True
                self.onset_joints = tuple(int(i) for i in over)
                self.onset_force = force_over
                self.onset_count += 1
                self.last_onset = None if t is None else float(t)
        else:
            torques_low = bool((a < self._release).all())
            force_low = not self._force_high
            if torques_low and force_low:
                self.in_contact = False
                self.falling_edge = True
                self.last_release = None if t is None else float(t)
        return self.in_contact
