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

"""The payload features on the hot path, in-process (test_hot_path's Harness, no DDS).

- with efforts (the estimator fed), ~/payload_capacity subscribed and clamping on, a
  14-joint sample still runs as many Python lines as a 7-joint one, and allocates no
  message;
- ~/payload_capacity equals the core's payload_capacity (its own g and J);
- the estimator is fed the average of each 10 ms of samples with efforts for every
  joint (checked against numpy means of the same samples), and nothing else.
"""

import copy
import re
from unittest import mock

import numpy as np
from test_hot_path import BAXTER
from test_hot_path import count_lines
from test_hot_path import Harness
from test_hot_path import PANDA
from test_hot_path import state

from manip_dynamics.core.limits import effort_limits
from manip_dynamics.core.limits import payload_capacity
from manip_dynamics.node.payload_feature import FEED_PERIOD
from payload_poses import messages
from payload_poses import PayloadArm
from payload_poses import SIX_POSES

CAPACITY = '~/payload_capacity'


def within_limits(model, rng, count, friction):
    """Draw (q, qd) states whose modelled torques stay within the effort limits."""
    limits = effort_limits(model)
    states = []
    while len(states) < count:
        q, qd = rng.uniform(-1, 1, model.n), rng.uniform(-0.5, 0.5, model.n)
        if np.all(np.abs(model.compute(q, qd, friction=friction).tau) < limits):
            states.append((q, qd))
    return states


def with_efforts(names, q, qd, effort, stamp):
    """A JointState with efforts."""
    msg = state(names, q, qd, stamp)
    msg.effort = [float(x) for x in effort]
    return msg


def test_line_count_with_the_payload_features(context):  # noqa: F811
    """Estimator fed, capacity subscribed, clamping on: lines do not grow with joints."""
    rng = np.random.default_rng(7)
    counts = {}
    for robot, joints in (('panda', None), ('baxter', BAXTER)):
        harness = Harness(context, robot, joints, command_clamp_to_limits=True)
        try:
            harness.subscribed[CAPACITY] = True
            names = list(harness.model.joint_names)
            n = len(names)
            msgs = [with_efforts(names, q, qd, rng.uniform(-1, 1, n), (k + 1, 0))
                    for k, (q, qd) in enumerate(within_limits(harness.model, rng, 5,
                                                              harness.friction))]
            for msg in msgs[:3]:
                harness.sample(msg, refresh=True)  # the estimator's history fills up
            counts[robot] = [count_lines(lambda m=m: harness.sample(m, refresh=True))
                             for m in msgs[3:]]
            assert CAPACITY in harness.published[-2][0], 'capacity published'
            assert harness.node.server.served.payload_feed.received == 5
        finally:
            harness.close()
    assert counts['panda'] == counts['baxter'], (
        f'Python line events per sample, 7 joints {counts["panda"]} vs 14 joints '
        f'{counts["baxter"]}: something of the payload features loops over joints')


def test_capacity_message_is_reused_and_matches_the_core(context):  # noqa: F811
    """~/payload_capacity: the same message object each sample; the core's value."""
    harness = Harness(context, subscribed=False, payload__mass=0.5,
                      payload__com=[0.0, 0.0, 0.05])
    try:
        harness.subscribed[CAPACITY] = True
        model = harness.model
        model.set_payload(0.5, (0.0, 0.0, 0.05))
        rng = np.random.default_rng(8)
        first = None
        for q, qd in within_limits(model, rng, 4, harness.friction):
            out = harness.sample(state(PANDA, q, qd), refresh=True)
            assert list(out) == [CAPACITY, '~/torques']
            first = first or out[CAPACITY]
            assert out[CAPACITY] is first
            expected = payload_capacity(model, q)
            assert abs(out[CAPACITY].data - expected) <= 1e-9 * expected, (q, expected)
    finally:
        harness.close()


def test_estimator_gets_10_ms_averages_of_full_effort_samples(context):  # noqa: F811
    """1 kHz samples: one estimator call per 10 ms, with the means (of the qdd in tau too);
    partial and NaN efforts are left out; samples without velocity make a block's qd None."""
    harness = Harness(context, subscribed=False)
    try:
        feed = harness.node.server.served.payload_feed
        rng = np.random.default_rng(9)
        calls = []
        with mock.patch.object(feed.estimator, 'add',
                               lambda t, q, qd, r, qdd: calls.append((t, q, qd, r, qdd))):
            kept = []
            for k in range(60):
                stamp = divmod(int(round((5.0 + 7e-4 * k) * 1e9)), 10 ** 9)
                t = stamp[0] + 1e-9 * stamp[1]
                q, qd, tau = rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7), rng.uniform(-5, 5, 7)
                if 20 <= k < 30:
                    qd = None
                msg = with_efforts(PANDA, q, qd, tau, stamp)
                if k % 7 == 3:
                    msg.effort = msg.effort[:5]            # partial: not fed
                elif k % 11 == 4:
                    msg.effort[2] = float('nan')           # not finite: not fed
                else:
                    terms = harness.model.compute(q, qd, friction=harness.friction)
                    kept.append((t, q, qd, tau - terms.tau))
                harness.sample(msg)
            harness.node.payload.estimate()  # flushes the last block, then resets
        assert feed.received == 0
        blocks = []  # consecutive samples within FEED_PERIOD of a block's first one
        for sample in kept:
            if not blocks or sample[0] - blocks[-1][0][0] >= FEED_PERIOD:
                blocks.append([])
            blocks[-1].append(sample)
        assert len(calls) == len(blocks) == 4
        for (t, q, qd, r, qdd), block in zip(calls, blocks):
            assert abs(t - np.mean([s[0] for s in block])) < 1e-9
            assert np.array_equal(qdd, np.zeros(7))  # the qdd in tau: acceleration_source zero
            np.testing.assert_allclose(q, np.mean([s[1] for s in block], axis=0), atol=1e-12)
            np.testing.assert_allclose(r, np.mean([s[3] for s in block], axis=0), atol=1e-9)
            if any(s[2] is None for s in block):
                assert qd is None
            else:
                np.testing.assert_allclose(qd, np.mean([s[2] for s in block], axis=0),
                                           atol=1e-12)
    finally:
        harness.close()


def test_a_second_clock_on_joint_states_is_skipped_and_named(context):  # noqa: F811
    """Two publishers 50 ms apart: the older clock's samples are skipped, so the payload is
    still estimated from the other; a refusal names the skipped samples and their cause."""
    arm = PayloadArm(1.2, [0.02, -0.01, 0.08], [0.0] * 6, seed=4)
    samples = list(arm.tour(SIX_POSES, hold=1.5, move=0.6, rate=200.0))
    for count, succeeds in ((len(samples), True), (40, False)):
        harness = Harness(context, subscribed=False, friction__viscous=[0.0] * 7,
                          friction__coulomb=[0.0] * 7)
        try:
            for msg in messages(samples[:count]):
                harness.sample(msg)
                second = copy.deepcopy(msg)
                t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec - 0.05
                second.header.stamp.sec, second.header.stamp.nanosec = \
                    divmod(int(round(t * 1e9)), 10 ** 9)
                harness.sample(second)
            success, message = harness.node.payload.estimate()
        finally:
            harness.close()
        if succeeds:
            assert success, message
            mass = float(re.search(r'mass ([0-9.]+) kg', message).group(1))
            assert abs(mass - 1.2) < 0.01, message
        else:
            assert not success, message
            assert '40 more were skipped and the estimator restarted 0 times because their ' \
                'stamps went back (two publishers on joint_states' in message, message
