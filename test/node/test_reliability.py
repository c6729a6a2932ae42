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

"""A running dynamics_node under a 10 kHz burst over DDS: latest state, bounded lag and memory.

The node's joint_states reader keeps the last 5 samples: under a burst it serves the
latest, its lag stays bounded, its resident memory does not grow, and once the burst is
over each new sample is answered and none of the burst is served late. The process's
memory and DDS queueing are the point, so the real node runs. The burst is shortened
for CI through MANIP_DYNAMICS_BURST_SECONDS (default 3 s; the full run is 10 s), its
structure and assertions kept. (Malformed floods: test_fuzz.py.)
"""

import os
import time

import numpy as np

from ros_harness import joint_state
from ros_harness import Session

PANDA = [f'panda_joint{i}' for i in range(1, 8)]
BURST_SECONDS = float(os.environ.get('MANIP_DYNAMICS_BURST_SECONDS', '3'))


def rss_kib(pid):
    """Return the resident set size of a process [KiB]."""
    with open(f'/proc/{pid}/status') as stream:
        for line in stream:
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    raise AssertionError('no VmRSS')


def index_of(msg):
    """Return the sample index that stamp_for encoded in a message's stamp."""
    return msg.header.stamp.sec * 1_000_000 + msg.header.stamp.nanosec // 1000


def stamp_for(i):
    """Encode sample index i in a stamp, recoverable by index_of."""
    return (i // 1_000_000, (i % 1_000_000) * 1000)


def stream(session, rate, seconds, make, on_tick=None):
    """Publish make(i) on joint_states at ``rate`` Hz for ``seconds``; return the count sent.

    The probe is spun every millisecond or so to keep receiving outputs.
    """
    start = time.monotonic()
    i = 0
    while True:
        now = time.monotonic()
        if now - start >= seconds:
            return i
        target = int((now - start) * rate)
        while i <= target:
            session.states.publish(make(i))
            i += 1
        for _ in range(10):
            session.probe.executor.spin_once(timeout_sec=0.0)
        if on_tick is not None:
            on_tick(i)
        ahead = (i / rate) - (time.monotonic() - start)
        if ahead > 0:
            time.sleep(min(ahead, 0.001))


def test_burst_keeps_latest_state_and_bounded_memory():
    """A 10 kHz burst: the node stays up, never falls behind, RSS bounded, latency recovers."""
    # Only ~/torques, shallow: the probe must not become the bottleneck it measures.
    session = Session({'robot_model': 'panda'}, namespace='burst', outputs=['torques'],
                      depth=10)
    try:
        session.publish_until_output(joint_state(PANDA, np.zeros(7)))
        pid = session.node.proc.pid
        rss_before = rss_kib(pid)
        q = np.linspace(-0.5, 0.5, 7)
        lags = []

        def record(i):
            for msg in session.outputs('torques'):
                lags.append(i - index_of(msg))
            session.outputs('torques').clear()

        def make(i):
            return joint_state(PANDA, q, np.zeros(7), stamp=stamp_for(i))
        sent = stream(session, 10_000.0, BURST_SECONDS, make, record)
        achieved = sent / BURST_SECONDS
        assert session.node.alive(), session.node.output()
        assert lags, 'no output during the burst'
        # bounded lag: keep-last 5 on the node plus what is in flight, not the whole burst
        tail = lags[len(lags) // 2:]
        assert max(tail) < 0.25 * achieved, (
            f'fell behind: lag {max(tail)} samples at {achieved:.0f} Hz')
        assert np.median(tail) <= np.median(lags[:len(lags) // 2]) + 0.02 * achieved, \
            'the lag grows during the burst'
        rss_after = rss_kib(pid)
        assert rss_after - rss_before < 50 * 1024, f'RSS grew {rss_after - rss_before} KiB'

        # back to a gentle stream: each sample is answered, and once the queue has been
        # drained only the new samples are (no backlog of the burst is served late)
        session.probe.clear()
        late = []
        for k in range(30):
            msg = make(10_000_000 + k)
            session.states.publish(msg)
            session.probe.spin_until(
                lambda: any(index_of(m) == 10_000_000 + k for m in session.outputs('torques')),
                10.0, 'an answer after the burst', session.node)
            if k >= 5:
                late += [index_of(m) for m in session.outputs('torques')
                         if index_of(m) < 10_000_000]
            session.outputs('torques').clear()
        assert not late, f'burst samples served after the burst: {late[:10]}'
        print(f'burst: {achieved:.0f} Hz for {BURST_SECONDS} s, {len(lags)} answers, '
              f'max lag {max(lags)}, RSS {rss_before} -> {rss_after} KiB')
    finally:
        assert session.close() == 0, session.node.output()
