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


"""The streamed zero-phase filter equals one filtfilt of the whole signal."""

import numpy as np
import pytest
import scipy.signal

from checks import assert_allclose
from manip_dynamics.identification.signals import FilterSettings
from manip_dynamics.identification.signals import ZeroPhaseDecimator

RATE = 1000.0


def signals(N, seed=0, n=2, position_noise=0.01):
    rng = np.random.default_rng(seed)
    t = np.arange(N) / RATE
    w = np.array([1.3, 2.9])[:n]
    q = np.sin(np.outer(t, w)) + position_noise * rng.standard_normal((N, n))
    qd = np.cos(np.outer(t, w)) * w + 0.01 * rng.standard_normal((N, n))
    tau = np.sin(np.outer(t, 2 * w)) + 0.1 * rng.standard_normal((N, n))
    return t, q, qd, tau


def reference(decimator, t, q, qd, tau, index):
    sos = decimator.sos
    qd_f = scipy.signal.sosfiltfilt(sos, qd, axis=0)
    return {'q': scipy.signal.sosfiltfilt(sos, q, axis=0)[index], 'qd': qd_f[index],
            'qdd': np.gradient(qd_f, 1.0 / RATE, axis=0)[index],
            'tau': scipy.signal.sosfiltfilt(sos, tau, axis=0)[index],
            'sgn': scipy.signal.sosfiltfilt(sos, np.sign(qd), axis=0)[index]}


@pytest.mark.parametrize('block, push', [(2000, 333), (8192, 5000), (100000, 40000)])
def test_stream_equals_whole_signal_filtfilt(block, push):
    """Any block and push size gives the whole-signal result in the kept interior."""
    t, q, qd, tau = signals(40000)
    decimator = ZeroPhaseDecimator(2, RATE, FilterSettings(), np.sign, block=block)
    for a in range(0, t.size, push):
        decimator.push(t[a:a + push], q[a:a + push], qd[a:a + push], tau[a:a + push])
    out = decimator.finish()
    index = np.round(out.t * RATE).astype(int)
    assert np.all(np.diff(index) == decimator.decimation) and decimator.decimation == 20
    assert index[0] >= decimator.edge and index[-1] < t.size - decimator.edge
    expected = reference(decimator, t, q, qd, tau, index)
    for name, value in expected.items():
        assert_allclose(getattr(out, name), value, 1e-8, name)


def test_jitter_is_removed_and_gaps_split_segments():
    """Jittered stamps land on the grid; a gap starts a new segment; old stamps drop."""
    t, q, qd, tau = signals(30000, position_noise=1e-5)
    jittered = t + 2e-4 * np.random.default_rng(1).uniform(-1, 1, t.size)
    keep = np.ones(t.size, dtype=bool)
    keep[15000:15100] = False  # a 100 ms gap
    stamps = jittered[keep]
    stamps[20000] = stamps[19999]  # a repeated stamp
    decimator = ZeroPhaseDecimator(2, RATE, FilterSettings(), np.sign)
    decimator.push(stamps, q[keep], qd[keep], tau[keep])
    out = decimator.finish()
    assert out.segments == 2 and len(out.gaps) == 1 and out.dropped == 1
    assert out.gaps[0] == pytest.approx(0.101, abs=1e-3)
    # The smooth position survives jitter: filtered q follows sin to the noise level.
    exact = np.sin(np.outer(out.t, [1.3, 2.9]))
    assert np.abs(out.q - exact).max() < 1e-3


def test_a_segment_whose_first_push_is_one_sample():
    """A gap that ends at a reader block's last message: the new segment's first push
    holds one sample. It is filtered like any other segment, nothing is NaN."""
    t, q, qd, tau = signals(30000, position_noise=1e-5)
    keep = np.ones(t.size, dtype=bool)
    keep[15000:15100] = False  # a 100 ms gap
    t, q, qd, tau = t[keep], q[keep], qd[keep], tau[keep]
    after = 15000  # the first sample after the gap
    decimator = ZeroPhaseDecimator(2, RATE, FilterSettings(), np.sign)
    for a, b in ((0, after), (after, after + 1), (after + 1, t.size)):
        decimator.push(t[a:b], q[a:b], qd[a:b], tau[a:b])
    out = decimator.finish()
    assert out.segments == 2 and len(out.gaps) == 1
    for name in ('q', 'qd', 'qdd', 'tau', 'sgn'):
        assert np.isfinite(getattr(out, name)).all(), name
    exact = np.sin(np.outer(out.t, [1.3, 2.9]))
    assert np.abs(out.q - exact).max() < 1e-3


def test_positions_only():
    """Without velocities, qd and qdd are derivatives of the filtered position."""
    t, q, _, tau = signals(20000, position_noise=1e-5)
    decimator = ZeroPhaseDecimator(2, RATE, FilterSettings(), np.sign, velocity=False)
    decimator.push(t, q, None, tau)
    out = decimator.finish()
    w = np.array([1.3, 2.9])
    assert np.abs(out.qd - np.cos(np.outer(out.t, w)) * w).max() < 1e-3
    assert np.abs(out.qdd + np.sin(np.outer(out.t, w)) * w ** 2).max() < 0.02
    assert not out.velocity_measured


def test_low_rate_input_lowers_cutoff_and_decimation():
    """A 20 Hz input is filtered at 8 Hz and kept whole."""
    decimator = ZeroPhaseDecimator(1, 20.0, FilterSettings(), np.sign)
    assert decimator.cutoff == pytest.approx(8.0) and decimator.decimation == 1
