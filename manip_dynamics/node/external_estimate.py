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

"""The node's external-torque estimate, contact detection and wrench estimate, per model.

:class:`ExternalEstimate` lives on a :class:`~manip_dynamics.node.served_model.ServedModel`
(a model swap builds a new one: the observer restarts with the model). The hot path calls
:meth:`ExternalEstimate.update` for every sample that carries all joints' efforts and
needs the estimate: an output that reads it is subscribed (``~/estimated_external_torques``,
``~/estimated_wrench``, ``~/contact``), or contact detection is on (a threshold set), which
runs whether anyone listens or not. It gives tau_ext = J^T h_e [N·m], h_e the UNKNOWN wrench
the end effector exerts on the environment (the seed's sign), from one of:

* ``momentum_observer``: :class:`~manip_dynamics.core.observer.MomentumObserver` fed the
  sample's stamp (never the wall clock), qd, tau_meas and the model's B, C, g, friction and
  J^T h_known (the wrench of ``~/external_wrench``, part of the model): no qdd needed. It
  restarts (estimate 0, integration from that sample's momentum) on the first sample, a
  non-increasing stamp, a gap longer than ``joint_state_timeout``, ``~/reset_estimator``,
  a change of estimator, and after samples that did not need the estimate.
* ``inverse_dynamics``: tau_meas - tau, tau with qdd from ``acceleration_source`` and the
  known wrench in it; ``~/reset_estimator`` stores the next residual as a bias
  (:class:`~manip_dynamics.core.observer.ResidualTare`).

Then :class:`~manip_dynamics.core.contact.ContactDetector` (hysteresis) and, when asked
for, the wrench by damped least squares
(:func:`~manip_dynamics.core.wrench_estimate.estimate_wrench`), refused with the
unobservable directions named when J is near-singular or has too few joints.
"""

import math

import numpy as np

from manip_dynamics.core.contact import ContactDetector
from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.errors import NonFiniteError
from manip_dynamics.core.estimation import external_torques
from manip_dynamics.core.observer import MomentumObserver
from manip_dynamics.core.observer import ResidualTare
from manip_dynamics.core.wrench_estimate import DEFAULT_RCOND
from manip_dynamics.core.wrench_estimate import estimate_wrench

#: The values of ``external_torque_estimator``.
ESTIMATORS = ('momentum_observer', 'inverse_dynamics')
#: The terms either estimator reads (the outputs that need the estimate declare them).
ESTIMATE_TERMS = frozenset(('B', 'C', 'g', 'friction', 'external', 'tau'))
#: The terms a sample computes for contact detection with nobody subscribed (J: the
#: force threshold's wrench estimate).
DETECTION_TERMS = ESTIMATE_TERMS | {'J'}


class ExternalEstimate:
    """Everything of the external-torque estimate that belongs to one model.

    Args:
        model: The :class:`~manip_dynamics.core.model.DynamicsModel`.

    Attributes:
        observer: The momentum observer; tare: the inverse-dynamics bias.
        detector: The contact detector (off until a threshold is set).
        estimator: The ``external_torque_estimator`` in use.
        detecting: Whether contact detection is on (then every sample with efforts runs).
        wrench_frame: ``header.frame_id`` of ``~/estimated_wrench``.
        in_end_effector_axes: Whether the wrench is given in end-effector axes.
        last_wrench: The last :class:`~manip_dynamics.core.wrench_estimate.WrenchEstimate`.
    """

    def __init__(self, model):
        n = model.n
        self.model = model
        self.observer = MomentumObserver(n, 50.0)
        self.tare = ResidualTare(n)
        self.detector = ContactDetector(np.zeros(n), names=model.joint_names)
        self.tau_ext = np.zeros(n)
        self._residual = np.zeros(n)
        self.estimator = None
        self.use_observer = True
        self.detecting = False
        self.running = False
        self.damping = 0.0
        self.directions = None
        self.in_end_effector_axes = False
        self.wrench_frame = model.base_frame
        self.last_wrench = None
        self.wrench_refusals = 0
        self._wrench_calls = 0
        self.samples = 0
        self.failures = 0
        self.restarts = 0
        self.last_restart = None
        self._sec0 = None
        self._t = None

    def configure(self, params):
        """Apply a parameter snapshot between two samples; the estimate's state is kept.

        Choosing another estimator starts it afresh (the observer restarts, the
        inverse-dynamics bias is forgotten, contact ends); a new gain, thresholds or
        joint_state_timeout apply from the next sample on.
        """
        estimator = params.external_torque_estimator
        if estimator != self.estimator:
            if self.estimator is not None:
                self.observer.reset('estimator')
                self.tare.clear()
                self.detector.reset()
                self.running = False
            self.estimator = estimator
            self.use_observer = estimator == 'momentum_observer'
        self.observer.gain = params.observer_gain
        self.observer.max_gap = params.joint_state_timeout
        contact = params.contact
        self.detector.configure(contact.torque_thresholds or np.zeros(self.model.n),
                                contact.release_ratio, contact.force_threshold)
        self.detecting = self.detector.enabled
        if not self.detecting:
            self.detector.reset()
        self.damping = params.wrench_estimate_damping
        self.directions = params.wrench_estimate_directions
        self.in_end_effector_axes = params.estimated_wrench_frame == 'end_effector'
        self.wrench_frame = (self.model.end_effector_frame if self.in_end_effector_axes
                             else self.model.base_frame)

    def reset(self):
        """Zero the estimate in use (``~/reset_estimator``); return what was reset."""
        self.detector.reset()
        if self.use_observer:
            self.observer.reset('reset')
            self.running = False
            return ('momentum observer restarts at the next sample with efforts: the '
                    'estimate is 0 there and follows the external torques from then on')
        self.tare.reset()
        return ('inverse-dynamics estimate: the residual of the next sample with efforts '
                'becomes the bias subtracted from then on')

    def idle(self):
        """Note a sample with efforts that did not need the estimate: restart when it does."""
        if self.running:
            self.observer.reset('paused')
            self.running = False

    def update(self, terms, sample, log):
        """Estimate tau_ext for one sample, then detect contact; set ``sample.tau_ext``.

        Args:
            terms: The sample's DynamicsTerms (B, C, g, friction, external, tau planned).
            sample: The :class:`~manip_dynamics.node.outputs.Sample` (with tau_meas); its
                tau_ext (None if the estimate failed) and in_contact are set.
            log: The node's ThrottledLog (a failed estimate, a contact onset).
        """
        stamp = sample.header.stamp
        if self._sec0 is None:
            self._sec0 = stamp.sec
        # Relative to the first stamp: 1 ms steps stay exact to 1e-16 s, not 2e-7 s.
        t = (stamp.sec - self._sec0) + 1e-9 * stamp.nanosec
        tau_ext = self.tau_ext
        try:
            if self.use_observer:
                self.running = True
                observer = self.observer
                observer.update(t, terms.qd, sample.tau_meas, terms.B, terms.C, terms.g,
                                terms.friction, terms.external, out=tau_ext)
                if observer.last_restart is not None:
                    self.restarts += 1
                    self.last_restart = (observer.last_restart, self._sec0 + t)
            else:
                self.tare.update(external_torques(sample.tau_meas, terms, self._residual),
                                 out=tau_ext)
            if not math.isfinite(float(tau_ext.sum())):
                raise NonFiniteError('tau_ext (the external-torque estimate overflowed)')
            sample.tau_ext = tau_ext
            if self.detecting:
                detector = self.detector
                force = None
                if detector.force_threshold > 0.0:
                    result = sample.wrench
                    force = result.wrench[:3] if result.ok else None
                sample.in_contact = detector.update(tau_ext, force, t)
        except Exception as err:  # noqa: B902 - the estimate is optional: whatever fails in
            # it (a DynamicsError as a rule) skips it for this sample; ~/torques is served
            sample.tau_ext = None
            self.failures += 1
            if self.use_observer:
                self.observer.reset('error')
            text = str(err) if isinstance(err, DynamicsError) else \
                f'{type(err).__name__}: {err}'
            log.warning('external_estimate', f'external-torque estimate skipped for this '
                        f'sample ({self.failures} so far): {text}')
            return
        self.samples += 1
        self._t = t
        if self.detecting and self.detector.rising_edge:
            log.warning('contact', self.onset_text(tau_ext, t))

    def wrench(self, terms, tau_ext):
        """Return the WrenchEstimate of tau_ext (base axes) at the sample's J."""
        J = terms.J if terms.J is not None else self.model.jacobian(terms.q)
        result = estimate_wrench(J, tau_ext, self.damping, DEFAULT_RCOND, self.directions)
        self.last_wrench = result
        self._wrench_calls += 1
        if not result.ok:
            self.wrench_refusals += 1
        return result

    def onset_text(self, tau_ext, t):
        """Return the WARN line of a contact onset: which joints (or the force) crossed."""
        d = self.detector
        parts = [f'{name} {tau_ext[i]:+.3g} N·m (threshold {d.thresholds[i]:g})'
                 for i, name in zip(d.onset_joints, d.onset_joint_names)]
        if d.onset_force and self.last_wrench is not None and self.last_wrench.ok:
            force = float(np.linalg.norm(self.last_wrench.wrench[:3]))
            parts.append(f'estimated force {force:.3g} N (threshold {d.force_threshold:g})')
        return (f'contact #{d.onset_count} at stamp {self._sec0 + t:.3f} s '
                f'({self.estimator}): over threshold: {", ".join(parts)}')

    def status(self):
        """Return (warn, message, values) for /diagnostics; starts a new reporting window.

        warn is True when the last wrench estimate of the window was refused (the message
        says why, naming the unobservable directions); a window without any wrench
        estimate (nobody asks for one) reports none.
        """
        d = self.detector
        values = {
            'estimator': self.estimator,
            'observer_gain': self.observer.gain,
            'samples_estimated': self.samples,
            'estimate_failures': self.failures,
            'observer_restarts': self.restarts,
            'observer_last_restart': '' if self.last_restart is None else
            f'{self.last_restart[0]} at stamp {self.last_restart[1]:.3f}',
            'inverse_dynamics_bias_norm': float(np.linalg.norm(self.tare.bias)),
            'contact_detection': 'on' if self.detecting else 'off',
            'in_contact': d.in_contact,
            'contact_count': d.onset_count,
            'last_onset_stamp': self._stamp(d.last_onset),
            'last_onset_joints': ', '.join(d.onset_joint_names) +
            (' (force)' if d.onset_force else ''),
            'last_release_stamp': self._stamp(d.last_release),
            'wrench_refusals': self.wrench_refusals,
        }
        result = self.last_wrench if self._wrench_calls else None
        self._wrench_calls = 0
        warn = result is not None and not result.ok
        if result is None:
            values['wrench_estimate'] = 'not asked for'
        elif result.ok:
            values['wrench_estimate'] = f'ok (condition {result.condition:.3g})'
        else:
            values['wrench_estimate'] = f'refused: {result.reason}'
        state = 'in contact' if d.in_contact else 'no contact'
        message = f'{self.estimator}; {state if self.detecting else "contact detection off"}'
        if warn:
            message = f'~/estimated_wrench not published: {result.reason}'
        return warn, message, values

    def _stamp(self, t):
        return '' if t is None else f'{self._sec0 + t:.3f}'
