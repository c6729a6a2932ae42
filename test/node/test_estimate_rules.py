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

"""The node's rules for the external-torque estimate, against closed forms, in-process.

An arm held still by a torque g(q) + J^T h_e has a constant external torque, for which
the observer's output is exactly the first-order step response
(1 - exp(-K_O (t - t0))) J^T h_e at every sample whatever the steps: that closed form
checks the sign, the use of the header stamps (irregular steps), every restart rule
(non-increasing stamp, a gap over joint_state_timeout, ~/reset_estimator, a change of
estimator, a model swap), a runtime gain change, and samples without efforts. The
inverse-dynamics estimate is exact per sample, which times the contact hysteresis sample
by sample. Then the wrench refusals (3 joints, a singular pose), the frames, and no NaN
ever published.
"""

import math
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from test_external_estimate import diagnostics
from test_external_estimate import ESTIMATES
from test_external_estimate import harness
from test_external_estimate import Warnings
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from checks import assert_allclose
from manip_dynamics import DynamicsModel
from manip_dynamics.core.robot_model import urdf_from_file
from manip_dynamics.core.robot_model import urdf_path_from_robot_name
from manip_dynamics.node.dynamics_node import DynamicsNode

Q = np.array([0.3, -0.4, 0.2, -2.0, 0.1, 1.7, 0.5])   # a regular Panda pose
H = np.array([4.0, -2.0, -20.0, 0.3, 0.1, 0.5])       # pushing down on a table, base axes
EST = '~/estimated_external_torques'


def hold(names, q, tau, t, velocity=True):
    """A JointState of an arm at rest at q measuring tau, stamped t [s] (None: no efforts)."""
    msg = JointState(name=list(names), position=[float(x) for x in q])
    if velocity:
        msg.velocity = [0.0] * len(names)
    if tau is not None:
        msg.effort = [float(x) for x in tau]
    sec = math.floor(t)
    msg.header.stamp = Time(sec=int(sec), nanosec=int(round((t - sec) * 1e9)))
    return msg


def held(node, q=Q, h=H):
    """Return (tau_meas, J^T h) of the arm held at q pushing with h (from the core)."""
    model = node.model
    external = model.jacobian(q).T @ h
    return model.gravity_torques(q) + external, external


def estimate(node, msg):
    """Feed one sample; return its published estimate (None if none was published)."""
    out = node.sample(msg)
    return None if EST not in out else np.array(out[EST].effort)


def step(t, t0, gain, value):
    """The first-order step response (1 - exp(-K (t - t0))) value."""
    return -math.expm1(-gain * (t - t0)) * value


def test_sign_stamps_restarts_and_gain_follow_the_closed_form(context):  # noqa: F811
    """Irregular stamps, then each restart rule and a gain change, sample by sample."""
    node = harness(context, joint_state_timeout=0.05)
    try:
        names = node.model.joint_names
        tau, ext = held(node)
        assert ext[1] > 5.0, 'pushing down loads joint 2 positively: tau_ext = +J^T h_e'
        node.sample(hold(names, Q, tau, 100.0), refresh=True)
        t0, gain, e = 100.0, 50.0, None
        rng = np.random.default_rng(3)
        t = 100.0
        for dt in rng.uniform(0.0005, 0.004, 40):  # irregular steps, all under the timeout
            t = round((t + dt) * 1e9) / 1e9         # the stamp's own value (whole ns)
            e = estimate(node, hold(names, Q, tau, t))
            assert_allclose(e, step(t, t0, gain, ext), 1e-9, f'step response at {t - t0:.4f}')
        # A repeated or an older stamp is skipped: the estimate stays, no restart.
        assert_allclose(estimate(node, hold(names, Q, tau, t)), e, 0.0, 'a repeated stamp')
        assert_allclose(estimate(node, hold(names, Q, tau, t - 0.05)), e, 0.0, 'an older one')
        for _ in range(5):
            t += 0.002
            e = estimate(node, hold(names, Q, tau, t))
        assert_allclose(e, step(t, t0, gain, ext), 1e-9, 'after a repeated stamp')
        # Samples without efforts publish no estimate and are stepped over (gap < timeout).
        assert estimate(node, hold(names, Q, None, t + 0.01)) is None
        t += 0.02
        assert_allclose(estimate(node, hold(names, Q, tau, t)), step(t, t0, gain, ext), 1e-9,
                        'across samples without efforts')
        # A gap longer than joint_state_timeout restarts.
        t += 0.06
        assert not estimate(node, hold(names, Q, tau, t)).any()
        t0 = t
        # A runtime gain change keeps the state: e_k = a e_k-1 + (1 - a) tau_ext, a = e^-K dt.
        for _ in range(10):
            t += 0.001
            e = estimate(node, hold(names, Q, tau, t))
        assert node.node.set_parameters([Parameter('observer_gain', value=10.0)])[0].successful
        for _ in range(10):
            t += 0.001
            a = math.exp(-10.0 * 0.001)
            e = a * e + (1.0 - a) * ext
            assert_allclose(estimate(node, hold(names, Q, tau, t)), e, 1e-9, 'new gain')
        # ~/reset_estimator: 0 at the next sample, then the step from there.
        success, message = node.node.resets.reset()
        assert success and 'momentum observer' in message, message
        t += 0.001
        assert not estimate(node, hold(names, Q, tau, t)).any()
        t0, gain = t, 10.0
        t += 0.003
        assert_allclose(estimate(node, hold(names, Q, tau, t)), step(t, t0, gain, ext), 1e-9,
                        'after reset')
        _, _, values = diagnostics(node)['external torques']
        assert values['last_restart'].startswith('reset'), values
        assert values['restarts'] == '3'  # first, gap, reset
        assert values['samples_skipped_same_stamp'] == '1', values
        assert values['samples_skipped_older_stamp'] == '1', values
    finally:
        node.close()


def test_inverse_dynamics_tare_and_estimator_switch(context):  # noqa: F811
    """The tare stores the next residual as bias; switching estimators starts afresh."""
    node = harness(context, external_torque_estimator='inverse_dynamics')
    try:
        names = node.model.joint_names
        tau, ext = held(node)
        error = np.linspace(-0.5, 0.7, 7)        # a model error, e.g. an unmodelled cable
        node.sample(hold(names, Q, tau + error, 10.0), refresh=True)
        assert_allclose(estimate(node, hold(names, Q, tau + error, 10.001)), ext + error, 1e-9,
                        'inverse dynamics: the residual, model error included')
        success, message = node.node.resets.reset()
        assert success and 'inverse-dynamics' in message, message
        assert not estimate(node, hold(names, Q, tau + error, 10.002)).any()
        free = node.model.gravity_torques(Q) + error
        assert_allclose(estimate(node, hold(names, Q, free, 10.003)), -ext, 1e-9,
                        'the push released after the tare')
        assert node.node.set_parameters(
            [Parameter('external_torque_estimator', value='momentum_observer')])[0].successful
        assert not estimate(node, hold(names, Q, tau, 10.004)).any(), 'the observer restarts'
        assert_allclose(estimate(node, hold(names, Q, tau, 10.006)),
                        step(10.006, 10.004, 50.0, ext), 1e-9, 'observer after the switch')
        assert node.node.set_parameters(
            [Parameter('external_torque_estimator', value='inverse_dynamics')])[0].successful
        assert_allclose(estimate(node, hold(names, Q, tau, 10.007)), ext, 1e-9,
                        'the bias was forgotten on the switch')
        bad = node.node.set_parameters([Parameter('external_torque_estimator', value='kalman')])
        assert not bad[0].successful and 'momentum_observer' in bad[0].reason
        assert not node.node.set_parameters([Parameter('observer_gain', value=0.0)])[0] \
            .successful
    finally:
        node.close()


def test_contact_hysteresis_sample_by_sample(context):  # noqa: F811
    """Onset above the threshold, release below ratio x threshold only, warnings, counts."""
    node = harness(context, external_torque_estimator='inverse_dynamics',
                   contact__torque_thresholds=[5.0, 2.0, 5.0, 5.0, 5.0, 5.0, 5.0],
                   contact__release_ratio=0.5)
    warnings = Warnings(node)
    try:
        names = node.model.joint_names
        g = node.model.gravity_torques(Q)
        levels = [0.0, 1.0, 2.5, 1.5, 1.1, 0.9, 1.5, 1.9, -2.1, -1.2, 0.2]
        expected = [False, False, True, True, True, False, False, False, True, True, False]
        flags = []
        for k, level in enumerate(levels):
            tau = g.copy()
            tau[1] += level
            out = node.sample(hold(names, Q, tau, 50.0 + 0.001 * k), refresh=k == 0)
            flags.append(out['~/contact'].data)
        assert flags == expected
        onsets = [line for line in warnings.lines if line.startswith('contact #')]
        assert onsets and 'panda_joint2 +2.5 N·m (threshold 2)' in onsets[0], warnings.lines
        assert '(inverse_dynamics): over threshold' in onsets[0], 'the estimator by name'
        level, message, values = diagnostics(node)['external torques']
        assert values['contact_count'] == '2' and values['in_contact'] == 'False'
        assert float(values['last_onset_stamp']) == pytest.approx(50.008)
        assert float(values['last_release_stamp']) == pytest.approx(50.010)
        assert values['last_onset_joints'] == 'panda_joint2'
    finally:
        node.close()


def test_detection_runs_with_nobody_subscribed_and_a_force_threshold(context):  # noqa: F811
    """Thresholds set, no subscriber: only ~/torques goes out, yet contact is detected."""
    node = harness(context, subscribed=(), external_torque_estimator='inverse_dynamics',
                   contact__torque_thresholds=[100.0] * 7, contact__force_threshold=15.0,
                   wrench_estimate_damping=0.0)
    warnings = Warnings(node)
    try:
        names = node.model.joint_names
        tau, _ = held(node)            # |f| = 20.5 N > 15 N, every torque below 100 N·m
        free = node.model.gravity_torques(Q)
        for k, sent in enumerate((free, tau, tau, 0.5 * (tau + free), free)):
            assert list(node.sample(hold(names, Q, sent, 7.0 + 0.001 * k), refresh=True)) == \
                ['~/torques']
            if k == 1:
                assert any('estimated force 20.5 N (threshold 15)' in line
                           for line in warnings.lines), warnings.lines
        _, _, values = diagnostics(node)['external torques']
        # Half the force (10.25 N) is above the release level 7.5 N: released only at free.
        assert values['contact_count'] == '1' and values['in_contact'] == 'False'
        assert float(values['last_release_stamp']) == pytest.approx(7.004)
        assert node.node.set_parameters_atomically([
            Parameter('contact.torque_thresholds', value=[0.0] * 7),
            Parameter('contact.force_threshold', value=0.0)]).successful
        estimated = node.node.server.served.external_torques.samples
        node.sample(hold(names, Q, tau, 8.0), refresh=True)
        assert node.node.server.served.external_torques.samples == estimated, 'detection off: idle'
        assert diagnostics(node)['external torques'][2]['contact_detection'] == 'off'
    finally:
        node.close()


def wrench_of(msg):
    """Return [f; mu] of a WrenchStamped."""
    f, m = msg.wrench.force, msg.wrench.torque
    return np.array([f.x, f.y, f.z, m.x, m.y, m.z])


def test_estimated_wrench_frames_and_refusals(context):  # noqa: F811
    """Base and end-effector axes; refused at a singular pose, with the direction named."""
    node = harness(context, external_torque_estimator='inverse_dynamics',
                   wrench_estimate_damping=0.0)
    warnings = Warnings(node)
    try:
        names = node.model.joint_names
        tau, _ = held(node)
        out = node.sample(hold(names, Q, tau, 1.0), refresh=True)
        assert out['~/estimated_wrench'].header.frame_id == 'panda_link0'
        assert_allclose(wrench_of(out['~/estimated_wrench']), H, 1e-8, 'base axes')
        assert node.node.set_parameters(
            [Parameter('estimated_wrench_frame', value='end_effector')])[0].successful
        out = node.sample(hold(names, Q, tau, 1.001))
        R, _ = node.model.frame_placement(Q, 'panda_hand')
        assert out['~/estimated_wrench'].header.frame_id == 'panda_hand'
        assert_allclose(wrench_of(out['~/estimated_wrench']), np.r_[R.T @ H[:3], R.T @ H[3:]],
                        1e-8, 'end-effector axes')
        singular = np.zeros(7)
        out = node.sample(hold(names, singular, held(node, singular)[0], 1.002))
        assert '~/estimated_wrench' not in out and EST in out and '~/contact' in out
        assert any('~/estimated_wrench not published: singular configuration' in line
                   for line in warnings.lines), warnings.lines
        level, message, values = diagnostics(node)['external torques']
        assert level == DiagnosticStatus.WARN
        assert 'no joint torque reveals the wrench direction' in message
        assert values['wrench_refusals'] == '1'
        out = node.sample(hold(names, Q, tau, 1.003))
        assert '~/estimated_wrench' in out
        assert diagnostics(node)['external torques'][0] == DiagnosticStatus.OK
        # Nobody asks for the wrench any more: no stale refusal on /diagnostics.
        node.subscribed['~/estimated_wrench'] = False
        node.sample(hold(names, singular, held(node, singular)[0], 1.004), refresh=True)
        level, _, values = diagnostics(node)['external torques']
        assert level == DiagnosticStatus.OK and values['wrench_estimate'] == 'not asked for'
    finally:
        node.close()


def test_three_joints_refuse_six_directions_and_serve_the_forces(context):  # noqa: F811
    """3 joints: no 6-D wrench (the directions named); the three forces when asked alone."""
    joints = ['panda_joint1', 'panda_joint2', 'panda_joint4']
    node = harness(context, joints=joints, external_torque_estimator='inverse_dynamics',
                   wrench_estimate_damping=0.0)
    warnings = Warnings(node)
    try:
        q = np.array([0.3, -0.4, -2.0])
        f = np.array([3.0, -2.0, -10.0, 0.0, 0.0, 0.0])
        tau, _ = held(node, q, f)
        out = node.sample(hold(joints, q, tau, 2.0), refresh=True)
        assert '~/estimated_wrench' not in out and EST in out
        _, message, _ = diagnostics(node)['external torques']
        assert 'only 3 joint(s) for 6 wrench direction(s)' in message, message
        assert any('not published: only 3 joint(s)' in line for line in warnings.lines)
        assert node.node.set_parameters([Parameter(
            'wrench_estimate_directions', value=['force.x', 'force.y', 'force.z'])])[0] \
            .successful
        out = node.sample(hold(joints, q, tau, 2.001))
        assert_allclose(wrench_of(out['~/estimated_wrench']), f, 1e-8, 'the forces alone')
        bad = node.node.set_parameters([Parameter('wrench_estimate_directions',
                                                  value=['force.x', 'force.w'])])
        assert not bad[0].successful and "unknown entries ['force.w']" in bad[0].reason
    finally:
        node.close()


def test_no_nan_or_inf_is_ever_published(context):  # noqa: F811
    """Random, huge, NaN and backwards inputs: every published number is finite."""
    rng = np.random.default_rng(9)
    for estimator in ('momentum_observer', 'inverse_dynamics'):
        node = harness(context, subscribed=ESTIMATES + ('~/forward_acceleration',),
                       external_torque_estimator=estimator, wrench_timeout=0.0,
                       contact__torque_thresholds=[1.0] * 7, contact__force_threshold=5.0)
        try:
            wrench = WrenchStamped()
            wrench.header.frame_id = 'panda_hand'
            wrench.wrench.force.z = 30.0
            node.node._on_wrench(wrench)
            names = node.model.joint_names
            published = 0
            for k in range(300):
                q = rng.uniform(-3, 3, 7) if k % 7 else np.zeros(7)
                tau = rng.choice([1.0, 1e3, 1e150, 1e300]) * rng.standard_normal(7)
                if k % 11 == 0:
                    tau[k % 7] = rng.choice([math.nan, math.inf, -math.inf])
                msg = hold(names, q, tau, 5.0 + 0.001 * (k % 50))  # stamps jump back too
                msg.velocity = list(rng.choice([0.0, 1.0, 1e100]) * rng.standard_normal(7))
                for topic, out in node.sample(msg, refresh=k == 0).items():
                    published += 1
                    values = [getattr(out, f) for f in ('effort', 'position', 'velocity',
                                                        'data') if hasattr(out, f)]
                    if hasattr(out, 'wrench'):
                        values.append(wrench_of(out))
                    if hasattr(out, 'points'):
                        values += [out.points[0].accelerations]
                    for v in values:
                        assert np.isfinite(np.asarray(v, dtype=float)).all(), (topic, v)
            assert published > 300
        finally:
            node.close()


def swap(node, urdf):
    """Hand the node a robot_description; wait for its loader and swap on the executor."""
    node._on_description(String(data=urdf))
    deadline = time.monotonic() + 20.0
    while node.loader.busy and time.monotonic() < deadline:
        time.sleep(0.01)
    node._check_stale()


def test_model_swap_restarts_the_observer(context):  # noqa: F811
    """A new robot_description builds a new observer: 0 at its first sample ('model')."""
    node = DynamicsNode(context=context, namespace='/swap_estimate', parameter_overrides=[
        Parameter('use_robot_description_topic', value=True)])
    try:
        for publisher in node.outputs.publishers.values():
            publisher.publish = lambda msg: None
        urdf = urdf_from_file(urdf_path_from_robot_name('panda'))
        names = [f'panda_joint{i}' for i in range(1, 8)]
        core = DynamicsModel.from_robot_name('panda')
        tau = core.gravity_torques(Q) + core.jacobian(Q).T @ H
        swap(node, urdf)
        first = node.server.served
        node.outputs.publishers[EST].get_subscription_count = lambda: 1
        for k in range(3):
            node._on_joint_state(hold(names, Q, tau, 3.0 + 0.01 * k))
        assert first.external_torques.tau_ext.any()
        swap(node, urdf.replace('<robot name="panda"', '<robot name="panda2"', 1))
        second = node.server.served
        assert second is not first and second.external_torques is not first.external_torques
        node._on_joint_state(hold(names, Q, tau, 3.03))
        assert not second.external_torques.tau_ext.any()
        assert second.external_torques.last_restart[0] == 'model'
    finally:
        node.destroy_node()


def held_push(node, push=5.0):
    """Return tau_meas of the arm held at Q with ``push`` N·m of external torque on joint 2."""
    external = np.zeros(node.model.n)
    external[1] = push
    return node.model.gravity_torques(Q) + external, external


@pytest.mark.parametrize('stream', ['each_state_twice', 'two_clocks'])
def test_stamps_that_do_not_advance_are_skipped_and_named(context, stream):
    """A stream whose stamps repeat or go back: no restart at each such sample, a warning
    and a WARN on /diagnostics that name the likely cause, and no contact chatter."""
    node = harness(context, contact__torque_thresholds=[3.0] * 7)
    warnings = Warnings(node)
    try:
        names = node.model.joint_names
        tau, external = held_push(node)
        onsets, estimates = 0, []
        for k in range(600):
            t = 100.0 + 0.001 * k
            if stream == 'each_state_twice':
                stamps = [t, t]
            else:  # a second publisher whose clock is 50 ms behind, interleaved
                stamps = [t, t - 0.05]
            for s in stamps:
                out = node.sample(hold(names, Q, tau, s), refresh=k == 0)
                estimates.append(np.array(out[EST].effort))
                onsets = node.node.server.served.external_torques.detector.onset_count
        level, message, values = diagnostics(node)['external torques']
    finally:
        node.close()
    assert level == DiagnosticStatus.WARN, message
    text = ' '.join(warnings.lines)
    if stream == 'two_clocks':
        assert 'two publishers' in message and 'two publishers' in text, (message, text)
        assert int(values['samples_skipped_older_stamp']) == 600
    else:
        assert 'published twice' in message and 'published twice' in text, (message, text)
        assert int(values['samples_skipped_same_stamp']) == 600
    assert values['restarts'] == '1', 'only the first sample starts the observer'
    # One stream of increasing stamps integrates: the push is seen, one onset.
    assert_allclose(estimates[-1], step(0.599, 0.0, 50.0, external), 1e-9, 'the push')
    assert onsets == 1, f'{onsets} contact onsets: chatter'


def test_unstamped_samples_are_integrated_over_their_receive_time(context):
    """Every stamp 0 (a driver that does not stamp): the observer integrates over the
    receive time, so a push is seen, with a warning and a WARN that say so."""
    node = harness(context, contact__torque_thresholds=[3.0] * 7)
    warnings = Warnings(node)
    try:
        names = node.model.joint_names
        tau, external = held_push(node)
        start = time.monotonic()
        for k in range(400):
            out = node.sample(hold(names, Q, tau, 0.0), refresh=k == 0)
            next_sample = start + 0.002 * (k + 1)  # 500 Hz, as a driver would send
            while time.monotonic() < next_sample:
                time.sleep(0.0005)
        served = node.node.server.served.external_torques
        onsets = served.detector.onset_count
        figures = diagnostics(node)
    finally:
        node.close()
    # 0.8 s = 40 time constants of K_O = 50 1/s: the estimate is the push.
    assert_allclose(np.array(out[EST].effort), external, 1e-6, 'the push')
    assert onsets == 1, f'{onsets} contact onsets'
    level, message, values = figures['external torques']
    assert level == DiagnosticStatus.OK, message
    assert values['restarts'] == '1' and int(values['samples_skipped_same_stamp']) == 0
    level, message, values = figures['joint_states']
    assert level == DiagnosticStatus.WARN and 'stamp 0' in message, message
    assert int(values['samples_unstamped']) == 400
    assert any('header stamp is 0' in line and 'receive time' in line
               for line in warnings.lines), warnings.lines


def test_an_identical_robot_description_changes_nothing(context):  # noqa: F811
    """Republished as it was (robot_state_publisher does), the description keeps the model
    and everything sized for it: the inverse-dynamics tare, the payload feed's samples."""
    node = DynamicsNode(context=context, namespace='/same_description', parameter_overrides=[
        Parameter('use_robot_description_topic', value=True),
        Parameter('external_torque_estimator', value='inverse_dynamics')])
    try:
        published = []
        for topic, publisher in node.outputs.publishers.items():
            publisher.publish = lambda msg, t=topic: published.append((t, msg))
        node.outputs.publishers[EST].get_subscription_count = lambda: 1
        urdf = urdf_from_file(urdf_path_from_robot_name('panda'))
        names = [f'panda_joint{i}' for i in range(1, 8)]
        core = DynamicsModel.from_robot_name('panda')
        tau = core.gravity_torques(Q) + core.jacobian(Q).T @ H
        swap(node, urdf)
        served = node.server.served
        node._on_joint_state(hold(names, Q, tau, 3.0))
        node.resets.reset()  # the tare: the next residual becomes the bias
        for k in range(1, 4):
            node._on_joint_state(hold(names, Q, tau, 3.0 + 0.01 * k))
        fed = served.payload_feed.received
        swap(node, urdf)  # the same text again
        assert node.server.served is served, 'an identical description rebuilt the model'
        published.clear()
        node._on_joint_state(hold(names, Q, tau, 3.1))
        estimate = [m for t, m in published if t == EST][-1]
        assert_allclose(np.array(estimate.effort), np.zeros(7), 1e-9, 'the tare is kept')
        assert served.payload_feed.received == fed + 1, 'the payload samples are kept'
        # A different description is still taken.
        swap(node, urdf.replace('<robot name="panda"', '<robot name="panda2"', 1))
        assert node.server.served is not served
    finally:
        node.destroy_node()


def test_a_stale_reference_acceleration_expires(context):  # noqa: F811
    """acceleration_source topic: a reference older than reference_timeout is no longer
    applied (qdd = 0, a throttled warning, WARN on /diagnostics); 0 never expires."""
    node = harness(context, subscribed=('~/effort_command',), acceleration_source='topic',
                   reference_timeout=10.0, external_torque_estimator='inverse_dynamics')
    warnings = Warnings(node)
    try:
        names = node.model.joint_names
        qdd = np.zeros(7)
        qdd[1] = 5.0
        node.node._on_reference(JointTrajectory(joint_names=list(names), points=[
            JointTrajectoryPoint(accelerations=list(qdd))]))

        def tau_minus_g(t):
            out = node.sample(hold(names, Q, None, t), refresh=True)
            return np.array(out['~/torques'].effort) - node.model.gravity_torques(Q)
        B = node.model.inertia(Q)
        assert_allclose(tau_minus_g(1.0), B @ qdd, 1e-9, 'a fresh reference is applied')
        assert node.node.set_parameters([Parameter('reference_timeout', value=0.05)])[0] \
            .successful
        time.sleep(0.1)  # real time: the reference is older than the timeout now
        assert_allclose(tau_minus_g(1.001), np.zeros(7), 1e-9, 'an expired reference')
        assert any('acceleration_source is topic but the last ~/reference_acceleration '
                   'arrived' in line and 'qdd = 0' in line for line in warnings.lines)
        level, message, values = diagnostics(node)['joint_states']
        assert level == DiagnosticStatus.WARN and 'qdd = 0' in message, message
        assert values['samples_without_reference'] == '1', values
        assert node.node.set_parameters([Parameter('reference_timeout', value=0.0)])[0] \
            .successful
        assert_allclose(tau_minus_g(1.002), B @ qdd, 1e-9, 'timeout 0: it never expires')
    finally:
        node.close()


def test_partial_efforts_are_warned_about_and_counted(context):  # noqa: F811
    """9 names, 9 positions, 7 efforts: no estimate, a throttled warning, /diagnostics WARN."""
    node = harness(context, contact__torque_thresholds=[3.0] * 7)
    warnings = Warnings(node)
    try:
        names = list(node.model.joint_names) + ['panda_finger_joint1', 'panda_finger_joint2']
        tau, _ = held(node)
        msg = hold(names, list(Q) + [0.0, 0.0], None, 2.0)
        msg.effort = [float(x) for x in tau]
        out = node.sample(msg, refresh=True)
        assert '~/torques' in out and EST not in out
        assert any('effort has 7 entries for 9 names' in line for line in warnings.lines)
        level, message, values = diagnostics(node)['joint_states']
        assert level == DiagnosticStatus.WARN and 'effort' in message, message
        assert values['samples_partial_effort'] == '1'
    finally:
        node.close()
