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

:class:`ExternalTorques` lives on a :class:`~manip_dynamics.node.served_model.ServedModel`
(a model swap builds a new one: the estimate restarts with the model). The hot path calls
:meth:`ExternalTorques.update` for every sample that carries all joints' efforts and
needs the estimate: an output that reads it is subscribed (``~/estimated_external_torques``,
``~/estimated_wrench``, ``~/contact``), or contact detection is on (a threshold set), which
runs whether anyone listens or not. The estimator ``external_torque_estimator`` names
(:data:`~manip_dynamics.node.estimators.ESTIMATORS`: the momentum observer or the
inverse-dynamics residual, behind one protocol) gives tau_ext = J^T h_e [N·m], h_e the
UNKNOWN wrench the end effector exerts on the environment (the seed's sign), fed the
sample's stamp (never the wall clock). A sample the estimator skips (a repeated or an
older stamp) keeps the last estimate; when that persists, a throttled warning and
/diagnostics name the likely cause.

Then :class:`~manip_dynamics.core.contact.ContactDetector` (hysteresis) and, when asked
for, the wrench by damped least squares
(:func:`~manip_dynamics.core.wrench_estimate.estimate_wrench`), refused with the
unobservable directions named when J is near-singular or has too few joints.
"""

import math
from typing import Any
from typing import Optional
from typing import TYPE_CHECKING
from typing import TypedDict

import numpy as np
from numpy.typing import NDArray

from manip_dynamics.core.contact import ContactDetector
from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.errors import NonFiniteError
from manip_dynamics.core.model import DynamicsModel
from manip_dynamics.core.terms import DynamicsTerms
from manip_dynamics.core.wrench_estimate import DEFAULT_RCOND
from manip_dynamics.core.wrench_estimate import estimate_wrench
from manip_dynamics.core.wrench_estimate import WrenchEstimate
from manip_dynamics.node.diagnostics import ThrottledLog
from manip_dynamics.node.estimators import ESTIMATORS
from manip_dynamics.node.estimators import TorqueEstimator
from manip_dynamics.node.schema import Snapshot

if TYPE_CHECKING:
    from manip_dynamics.node.outputs import Sample

#: The terms every estimator reads (the outputs that need the estimate declare them).
ESTIMATE_TERMS = frozenset(('B', 'C', 'g', 'friction', 'external', 'tau'))
#: The terms a sample computes for contact detection with nobody subscribed (J: the
#: force threshold's wrench estimate).
DETECTION_TERMS = ESTIMATE_TERMS | {'J'}
#: What a skipped sample's stamp says about the stream, for the warning and /diagnostics.
SKIP_CAUSES = {
    'same_stamp': ('joint_states stamps repeat (each state published twice, or a driver '
                   'that stamps at a lower rate than it publishes?)'),
    'older_stamp': ('joint_states stamps go backwards (two publishers on joint_states with '
                    'their own clocks, e.g. a driver and a simulator?)'),
}
#: /diagnostics turns WARN when more than this share of a period's samples was skipped.
SKIP_WARN_SHARE = 0.01


class _Window(TypedDict):
    """What the stamps did in one /diagnostics period."""

    samples: int
    skipped: int
    stamp_restarts: int
    cause: Optional[str]


def _new_window() -> _Window:
    return {'samples': 0, 'skipped': 0, 'stamp_restarts': 0, 'cause': None}


class ExternalTorques:
    """Everything of the external-torque estimate that belongs to one model.

    Args:
        model: The :class:`~manip_dynamics.core.model.DynamicsModel`.

    Attributes:
        estimator: The :class:`~manip_dynamics.node.estimators.TorqueEstimator` in use
            (None until the first configure).
        detector: The contact detector (off until a threshold is set).
        detecting: Whether contact detection is on (then every sample with efforts runs).
        tau_ext: The last estimate [N·m] (the buffer the outputs read).
        wrench_frame: ``header.frame_id`` of ``~/estimated_wrench``.
        in_end_effector_axes: Whether the wrench is given in end-effector axes.
        last_wrench: The last :class:`~manip_dynamics.core.wrench_estimate.WrenchEstimate`.
        samples: Samples estimated; failures: estimates that failed; restarts: estimator
            restarts; last_restart: (reason, stamp [s]) of the last one; skipped: samples
            skipped by their stamps, by cause.
    """

    def __init__(self, model: DynamicsModel) -> None:
        n = model.n
        self.model = model
        self.estimator: Optional[TorqueEstimator] = None
        self.detector = ContactDetector(np.zeros(n), names=model.joint_names)
        self.tau_ext = np.zeros(n)
        self.detecting = False
        self.running = False
        self.damping = 0.0
        self.directions: Optional[tuple[str, ...]] = None
        self.in_end_effector_axes = False
        self.wrench_frame = model.base_frame
        self.last_wrench: Optional[WrenchEstimate] = None
        self.wrench_refusals = 0
        self._wrench_calls = 0
        self.samples = 0
        self.failures = 0
        self.restarts = 0
        self.last_restart: Optional[tuple[str, float]] = None
        self.skipped = {cause: 0 for cause in SKIP_CAUSES}
        self._window = _new_window()
        self._sec0: Optional[int] = None
        self._t: Optional[float] = None

    @property
    def name(self) -> Optional[str]:
        """The ``external_torque_estimator`` in use."""
        return None if self.estimator is None else self.estimator.name

    def configure(self, params: Snapshot) -> None:
        """Apply a parameter snapshot between two samples; the estimate's state is kept.

        Choosing another estimator starts it afresh (a new estimator, contact ends); a
        new gain, thresholds or joint_state_timeout apply from the next sample on.
        """
        name = params.external_torque_estimator
        if name != self.name:
            if self.estimator is not None:
                self.detector.reset()
                self.running = False
            estimator = self.estimator = ESTIMATORS[name](self.model.n)
            estimator.restart('first' if self.samples == 0 else 'estimator')
        self._estimator.configure(params)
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

    @property
    def _estimator(self) -> TorqueEstimator:
        """The estimator in use (the first :meth:`configure` chooses it)."""
        if self.estimator is None:
            raise DynamicsError('external-torque estimate: no estimator configured yet')
        return self.estimator

    def restart(self, reason: str) -> None:
        """Restart the estimator at the next sample (a new model, ...)."""
        self._estimator.restart(reason)
        self.running = False

    def reset(self) -> str:
        """Tare the estimate in use (``~/reset_estimator``); return what was reset."""
        self.detector.reset()
        self.running = False
        return self._estimator.reset()

    def idle(self) -> None:
        """Note a sample with efforts that did not need the estimate: restart when it does."""
        if self.running:
            self._estimator.restart('paused')
            self.running = False

    def update(self, terms: DynamicsTerms, sample: 'Sample', log: ThrottledLog) -> None:
        """Estimate tau_ext for one sample, then detect contact; set ``sample.tau_ext``.

        Args:
            terms: The sample's DynamicsTerms (B, C, g, friction, external, tau planned).
            sample: The :class:`~manip_dynamics.node.outputs.Sample` (with tau_meas); its
                tau_ext (None if the estimate failed) and in_contact are set.
            log: The node's ThrottledLog (a failed estimate, a contact onset, stamps).
        """
        sec, nanosec = sample.time()
        if self._sec0 is None:
            self._sec0 = sec
        sec0 = self._sec0
        # Relative to the first stamp: 1 ms steps stay exact to 1e-16 s, not 2e-7 s.
        t = (sec - sec0) + 1e-9 * nanosec
        tau_ext = self.tau_ext
        estimator = self._estimator
        window = self._window
        window['samples'] += 1
        try:
            self.running = True
            assert sample.tau_meas is not None  # the hot path estimates samples with efforts
            estimator.update(t, terms, sample.tau_meas, tau_ext)
            skip = estimator.last_skip
            if skip is not None:
                self._skipped(skip, t, log)
                sample.tau_ext = tau_ext
                sample.in_contact = self.detector.in_contact
                return
            restart = estimator.last_restart
            if restart is not None:
                self.restarts += 1
                self.last_restart = (restart, sec0 + t)
                if restart == 'stamp':
                    window['stamp_restarts'] += 1
                    window['cause'] = 'older_stamp'
            if not math.isfinite(float(tau_ext.sum())):
                raise NonFiniteError('tau_ext (the external-torque estimate overflowed)')
            sample.tau_ext = tau_ext
            if self.detecting:
                detector = self.detector
                force = None
                if detector.force_threshold > 0.0:
                    result = sample.wrench
                    wrench = None if result is None else result.wrench
                    force = None if wrench is None else wrench[:3]
                sample.in_contact = detector.update(tau_ext, force, t)
        except Exception as err:  # noqa: B902 - the estimate is optional: whatever fails in
            # it (a DynamicsError as a rule) skips it for this sample; ~/torques is served
            sample.tau_ext = None
            self.failures += 1
            estimator.restart('error')
            text = str(err) if isinstance(err, DynamicsError) else \
                f'{type(err).__name__}: {err}'
            log.warning('external_estimate', f'external-torque estimate skipped for this '
                        f'sample ({self.failures} so far): {text}')
            return
        self.samples += 1
        self._t = t
        if self.detecting and self.detector.rising_edge:
            log.warning('contact', self.onset_text(tau_ext, t))

    def _skipped(self, cause: str, t: float, log: ThrottledLog) -> None:
        """Count a sample the estimator skipped by its stamp, and warn (throttled)."""
        self.skipped[cause] += 1
        window = self._window
        window['skipped'] += 1
        window['cause'] = cause
        total = sum(self.skipped.values())
        log.warning(f'stamps:{cause}', f'{self.name}: {total} samples skipped so far, the '
                    f'last at stamp {self._origin + t:.9f} s: {SKIP_CAUSES[cause]}; the '
                    'estimate needs one stream with increasing header stamps')

    def wrench(self, terms: DynamicsTerms, tau_ext: NDArray[np.float64]) -> WrenchEstimate:
        """Return the WrenchEstimate of tau_ext (base axes) at the sample's J."""
        J = terms.J if terms.J is not None else self.model.jacobian(terms.q)
        result = estimate_wrench(J, tau_ext, self.damping, DEFAULT_RCOND, self.directions)
        self.last_wrench = result
        self._wrench_calls += 1
        if not result.ok:
            self.wrench_refusals += 1
        return result

    def onset_text(self, tau_ext: NDArray[np.float64], t: float) -> str:
        """Return the WARN line of a contact onset: which joints (or the force) crossed."""
        d = self.detector
        parts = [f'{name} {tau_ext[i]:+.3g} N·m (threshold {d.thresholds[i]:g})'
                 for i, name in zip(d.onset_joints, d.onset_joint_names)]
        wrench = None if self.last_wrench is None else self.last_wrench.wrench
        if d.onset_force and wrench is not None:
            force = float(np.linalg.norm(wrench[:3]))
            parts.append(f'estimated force {force:.3g} N (threshold {d.force_threshold:g})')
        return (f'contact #{d.onset_count} at stamp {self._origin + t:.3f} s '
                f'({self.name}): over threshold: {", ".join(parts)}')

    def status(self) -> tuple[bool, str, dict[str, Any]]:
        """Return (warn, message, values) for /diagnostics; starts a new reporting window.

        warn is True when the last wrench estimate of the window was refused (the message
        says why, naming the unobservable directions), or when more than
        :data:`SKIP_WARN_SHARE` of the window's samples were skipped or restarted the
        estimator by their stamps (the message names the likely cause). A window without
        any wrench estimate (nobody asks for one) reports none.
        """
        d = self.detector
        values: dict[str, Any] = {
            'estimator': self.name,
            'samples_estimated': self.samples,
            'estimate_failures': self.failures,
            'restarts': self.restarts,
            'last_restart': '' if self.last_restart is None else
            f'{self.last_restart[0]} at stamp {self.last_restart[1]:.3f}',
            'samples_skipped_same_stamp': self.skipped['same_stamp'],
            'samples_skipped_older_stamp': self.skipped['older_stamp'],
        }
        values.update(self._estimator.status())
        values.update({
            'contact_detection': 'on' if self.detecting else 'off',
            'in_contact': d.in_contact,
            'contact_count': d.onset_count,
            'last_onset_stamp': self._stamp(d.last_onset),
            'last_onset_joints': ', '.join(d.onset_joint_names) +
            (' (force)' if d.onset_force else ''),
            'last_release_stamp': self._stamp(d.last_release),
            'wrench_refusals': self.wrench_refusals,
        })
        result = self.last_wrench if self._wrench_calls else None
        self._wrench_calls = 0
        if result is None:
            values['wrench_estimate'] = 'not asked for'
        elif result.ok:
            values['wrench_estimate'] = f'ok (condition {result.condition:.3g})'
        else:
            values['wrench_estimate'] = f'refused: {result.reason}'
        window = self._window
        broken = window['skipped'] + window['stamp_restarts']
        stamps_warn = broken >= 2 and broken > SKIP_WARN_SHARE * window['samples']
        state = 'in contact' if d.in_contact else 'no contact'
        message = f'{self.name}; {state if self.detecting else "contact detection off"}'
        problems = []
        if result is not None and not result.ok:
            problems.append(f'~/estimated_wrench not published: {result.reason}')
        cause = window['cause']
        if stamps_warn and cause is not None:
            problems.append(f'{broken} of {window["samples"]} samples in this period skipped '
                            f'or restarted the estimate: {SKIP_CAUSES[cause]}')
        if problems:
            message = '; '.join(problems)
        self._window = _new_window()
        return bool(problems), message, values

    @property
    def _origin(self) -> int:
        """The first sample's stamp [s] (whole seconds), the origin of the relative t."""
        return 0 if self._sec0 is None else self._sec0

    def _stamp(self, t: Optional[float]) -> str:
        return '' if t is None else f'{self._origin + t:.3f}'
