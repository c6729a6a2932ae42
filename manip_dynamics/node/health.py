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

"""Health bookkeeping of the node, free of ROS: sample counters and compute timing.

:class:`SampleStats` counts accepted and rejected samples (by reason) and the
per-sample compute time over a reporting window; :func:`classify` maps the
error that rejected a sample to its /diagnostics counter.
"""

from typing import Optional

from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import ForeignSampleError
from manip_dynamics.core.errors import MissingJointError
from manip_dynamics.core.errors import NonFiniteError

#: Reasons a joint_states sample is rejected, as counted on /diagnostics
#: ('ignored' samples, without any configured joint, are counted apart).
REJECT_REASONS = ('missing_joint', 'duplicate_joint', 'length_mismatch', 'non_finite',
                  'overflow', 'internal', 'other')


def classify(err: Exception) -> str:
    """Map an exception raised for a sample to 'ignored' or one of REJECT_REASONS."""
    if isinstance(err, ForeignSampleError):
        return 'ignored'
    if isinstance(err, MissingJointError):
        return 'missing_joint' if err.missing else 'duplicate_joint'
    if isinstance(err, NonFiniteError):
        return 'non_finite'
    if isinstance(err, DimensionError):
        return 'length_mismatch'
    reason = getattr(err, 'reason', None)
    return reason if reason in REJECT_REASONS else 'other'


#: What an accepted sample may be served without, and why: the caveats counted.
CAVEATS = {
    'partial_effort': 'effort with fewer or more entries than name: no estimate from it',
    'without_reference': 'acceleration_source topic without a fresh reference: qdd = 0',
    'unstamped': 'header stamp 0: the estimators use the receive time',
}


class SampleStats:
    """Counts and compute time of samples, totals plus a window reset at each report."""

    def __init__(self, now: float) -> None:
        self.accepted = 0
        self.rejected = dict.fromkeys(REJECT_REASONS, 0)
        self.ignored = 0
        self.skipped: dict[str, int] = {}
        #: Accepted samples served with a caveat, by kind (see :data:`CAVEATS`).
        self.caveats = dict.fromkeys(CAVEATS, 0)
        self._window_caveats = dict.fromkeys(CAVEATS, 0)
        self.last_sample: Optional[float] = None
        self._window_start = now
        self._window_count = 0
        self._compute_sum = 0.0
        self._compute_max = 0.0

    @property
    def rejected_total(self) -> int:
        """All rejected samples since start."""
        return sum(self.rejected.values())

    def accept(self, now: float, compute_seconds: float) -> None:
        """Record an accepted sample received at ``now`` that took ``compute_seconds``."""
        self.accepted += 1
        self.last_sample = now
        self._window_count += 1
        self._compute_sum += compute_seconds
        if compute_seconds > self._compute_max:
            self._compute_max = compute_seconds

    def reject(self, reason: str) -> None:
        """Record a rejected sample."""
        self.rejected[reason] += 1

    def caveat(self, kind: str) -> None:
        """Record an accepted sample served with a caveat of ``kind`` (see :data:`CAVEATS`)."""
        self.caveats[kind] += 1
        self._window_caveats[kind] += 1

    def window_caveats(self) -> dict[str, int]:
        """Return {kind: count} of the caveats of the current window."""
        return dict(self._window_caveats)

    def skip(self, topic: str) -> None:
        """Record an optional output that could not be built for an accepted sample."""
        self.skipped[topic] = self.skipped.get(topic, 0) + 1

    def report(self, now: float) -> dict[str, Optional[float]]:
        """Return the window's figures (rate [Hz], compute mean/max [µs]) and start a new one."""
        span = max(now - self._window_start, 1e-9)
        count = self._window_count
        figures: dict[str, Optional[float]] = {
            'input_rate_hz': count / span,
            'compute_mean_us': 1e6 * self._compute_sum / count if count else 0.0,
            'compute_max_us': 1e6 * self._compute_max,
            'samples_accepted': self.accepted,
            'samples_rejected': self.rejected_total,
            'samples_ignored': self.ignored,
            'last_sample_age_s': None if self.last_sample is None else now - self.last_sample,
        }
        for reason, value in self.rejected.items():
            figures[f'rejected.{reason}'] = value
        for topic, value in self.skipped.items():
            figures[f'skipped.{topic[2:]}'] = value
        for kind, value in self.caveats.items():
            figures[f'samples_{kind}'] = value
            figures[f'samples_{kind}_in_period'] = self._window_caveats[kind]
            self._window_caveats[kind] = 0
        self._window_start = now
        self._window_count = 0
        self._compute_sum = 0.0
        self._compute_max = 0.0
        return figures
