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

"""Tests of manip_dynamics.core.contact: onset above threshold, release below ratio x threshold.

Sequences of |tau_ext| written by hand walk through the hysteresis band,
per-joint switches, the optional force level and argument checks; a noisy
signal near the threshold shows that the band removes chatter that a
single level would produce. Timing on a simulated push is in
test_observer_closed_loop.py.
"""

import math

import numpy as np
import pytest

from manip_dynamics.core.contact import ContactDetector
from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.errors import NonFiniteError

NAMES = ('j1', 'j2', 'j3')


def test_onset_above_threshold_and_release_only_below_ratio_times_threshold():
    """Contact starts at |tau| > th and holds through the band down to ratio x th."""
    detector = ContactDetector([2.0, 4.0, 0.0], release_ratio=0.5, names=NAMES)
    assert detector.enabled and not detector.in_contact
    steps = [
        ([1.9, 0.0, 50.0], False, False, False),   # joint 3 is off, others below
        ([2.0, 0.0, 0.0], False, False, False),    # equal is not over
        ([-2.1, 0.0, 0.0], True, True, False),     # onset on j1 (magnitude)
        ([1.5, 3.9, 0.0], True, False, False),     # inside the band: holds
        ([0.99, 2.5, 0.0], True, False, False),    # j1 released, j2 still above 2.0
        ([0.99, -1.99, 0.0], False, False, True),  # every joint below ratio x th
        ([1.5, 3.0, 0.0], False, False, False),    # in the band but not over: stays off
        ([0.0, 4.5, 0.0], True, True, False),      # onset on j2
    ]
    for k, (tau, contact, rising, falling) in enumerate(steps):
        assert detector.update(np.array(tau), t=0.1 * k) is contact, f'step {k}'
        assert (detector.rising_edge, detector.falling_edge) == (rising, falling), f'step {k}'
    assert detector.onset_count == 2
    assert detector.onset_joints == (1,) and detector.onset_joint_names == ('j2',)
    assert detector.last_onset == pytest.approx(0.7)
    assert detector.last_release == pytest.approx(0.5)


def test_onset_names_every_joint_over_threshold():
    """onset_joints lists all joints above their level at the onset sample."""
    detector = ContactDetector([1.0, 1.0, 1.0])
    detector.update(np.array([1.5, 0.2, -3.0]))
    assert detector.onset_joints == (0, 2) and detector.onset_joint_names == ('0', '2')
    assert detector.last_onset is None  # no stamp given


def test_release_ratio_one_means_no_band():
    """With release_ratio = 1 the contact ends as soon as every |tau| < th."""
    detector = ContactDetector([1.0], release_ratio=1.0)
    assert detector.update(np.array([1.1]))
    assert not detector.update(np.array([0.999]))


def test_the_band_removes_chatter_that_a_single_level_shows():
    """A noisy signal crossing the threshold: one onset with the band, many without."""
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 2.0, 1e-3)
    signal = np.where((t > 0.5) & (t < 1.5), 3.0, 0.0) + 0.3 * rng.standard_normal(t.size)
    level = 2.8  # just below the plateau: noise crosses it constantly
    banded = ContactDetector([level], release_ratio=0.5)
    single = ContactDetector([level], release_ratio=1.0)
    for k, x in enumerate(signal):
        banded.update(np.array([x]), t=t[k])
        single.update(np.array([x]), t=t[k])
    assert banded.onset_count == 1
    assert 0.5 <= banded.last_onset < 0.52 and 1.5 <= banded.last_release < 1.52
    assert single.onset_count > 20


def test_all_zero_thresholds_switch_the_detector_off():
    """Zeros everywhere and no force level: never in contact, whatever the torques."""
    detector = ContactDetector([0.0, 0.0], force_threshold=0.0)
    assert not detector.enabled
    for tau in ([1e6, -1e6], [0.0, 0.0]):
        assert not detector.update(np.array(tau), force=[1e6, 0.0, 0.0])
    assert detector.onset_count == 0


def test_force_threshold_starts_and_holds_a_contact():
    """The force norm can start a contact; release then also needs the force below ratio."""
    detector = ContactDetector([0.0, 0.0], release_ratio=0.5, force_threshold=10.0)
    assert detector.enabled
    assert not detector.update(np.zeros(2), force=[6.0, 0.0, 8.0])   # norm 10: not over
    assert detector.update(np.zeros(2), force=[6.0, 0.0, 8.1])       # over
    assert detector.onset_force and detector.onset_joints == ()
    assert detector.update(np.zeros(2), force=[5.0, 0.0, 0.0])       # in the band
    # No trustworthy wrench for a while: the last known force level holds.
    assert detector.update(np.zeros(2), force=None)
    assert not detector.update(np.zeros(2), force=4.9)               # a norm is accepted
    assert detector.falling_edge
    # Without a force, the force level starts nothing.
    assert not detector.update(np.zeros(2), force=None)


def test_torque_and_force_levels_together():
    """Contact by torque ends only when the force is low too (and vice versa)."""
    detector = ContactDetector([1.0, 1.0], release_ratio=0.5, force_threshold=20.0)
    assert detector.update(np.array([0.0, 1.2]), force=[12.0, 0.0, 0.0])
    assert not detector.onset_force and detector.onset_joints == (1,)
    assert detector.update(np.array([0.0, 0.1]), force=[12.0, 0.0, 0.0])  # force >= 10
    assert not detector.update(np.array([0.0, 0.1]), force=[9.0, 0.0, 0.0])


def test_configure_changes_levels_and_keeps_the_state():
    """New levels apply from the next update; a bad set changes nothing."""
    detector = ContactDetector([2.0, 2.0])
    assert detector.update(np.array([2.5, 0.0]))
    detector.configure([10.0, 10.0], release_ratio=0.8)
    assert detector.in_contact
    assert detector.update(np.array([7.9, 0.0])) is False  # below 0.8 x 10
    with pytest.raises(InvalidParameterError):
        detector.configure([1.0, -1.0])
    with pytest.raises(DimensionError):
        detector.configure([1.0, 1.0, 1.0])
    assert detector.thresholds.tolist() == [10.0, 10.0] and detector.release_ratio == 0.8


def test_reset_leaves_contact_without_a_release_edge():
    """reset() clears the state (a tare), keeping the onset count."""
    detector = ContactDetector([1.0])
    detector.update(np.array([2.0]), t=1.0)
    detector.reset()
    assert not detector.in_contact and not detector.falling_edge
    assert detector.onset_count == 1 and detector.last_onset == 1.0
    assert detector.update(np.array([2.0]))
    assert detector.onset_count == 2


@pytest.mark.parametrize('kwargs, name', [
    (dict(thresholds=[1.0, -0.1]), r'contact\.torque_thresholds\[1\] \(j2\)'),
    (dict(thresholds=[1.0, math.nan]), 'contact.torque_thresholds'),
    (dict(thresholds=[1.0, math.inf]), 'contact.torque_thresholds'),
    (dict(thresholds=[1.0, 1.0], release_ratio=0.0), 'contact.release_ratio'),
    (dict(thresholds=[1.0, 1.0], release_ratio=1.5), 'contact.release_ratio'),
    (dict(thresholds=[1.0, 1.0], release_ratio=math.nan), 'contact.release_ratio'),
    (dict(thresholds=[1.0, 1.0], force_threshold=-1.0), 'contact.force_threshold'),
    (dict(thresholds=[1.0, 1.0], force_threshold=math.inf), 'contact.force_threshold'),
    (dict(thresholds=[1.0, 1.0], force_threshold='high'), 'contact.force_threshold'),
])
def test_arguments_are_validated(kwargs, name):
    """Bad levels raise InvalidParameterError naming the parameter (and the joint)."""
    with pytest.raises(InvalidParameterError, match=name):
        ContactDetector(names=('j1', 'j2'), **kwargs)


def test_wrong_length_or_non_finite_input_raises_and_keeps_the_state():
    """update() refuses a tau_ext of the wrong length or with NaN, and a NaN force."""
    detector = ContactDetector([1.0, 1.0], force_threshold=5.0, names=('a', 'b'))
    with pytest.raises(DimensionError):
        detector.update(np.zeros(3))
    with pytest.raises(NonFiniteError, match=r'index 1 \(b\)'):
        detector.update(np.array([0.0, math.nan]))
    with pytest.raises(NonFiniteError):
        detector.update(np.zeros(2), force=[math.nan, 0.0, 0.0])
    with pytest.raises(DimensionError):
        ContactDetector([1.0, 1.0], names=('a', 'b', 'c'))
    assert not detector.in_contact and detector.onset_count == 0


def test_the_largest_finite_torques_are_judged_not_refused():
    """Entries near the largest double are finite: |a| + |b| overflows, the check must not."""
    detector = ContactDetector([1.0, 1.0, 1.0], names=('a', 'b', 'c'))
    assert detector.update(np.array([1e308, -1e308, 0.0]))
    assert detector.onset_joints == (0, 1)
    with pytest.raises(NonFiniteError, match=r'index 2 \(c\)'):
        detector.update(np.array([1e308, -1e308, math.inf]))
