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

"""The external-torque estimators the node can run, behind one small protocol; free of ROS.

An estimator turns the samples that carry measured efforts into tau_ext = J^T h_e [N·m],
h_e the UNKNOWN wrench the end effector exerts on the environment (the known wrench of
``~/external_wrench`` is part of the model, in ``terms.external`` and ``terms.tau``). The
node (:mod:`manip_dynamics.node.external_estimate`) calls every estimator the same way,
through :class:`TorqueEstimator`; ``external_torque_estimator`` chooses one of
:data:`ESTIMATORS` by name. A third estimator is one class here and one entry in
:data:`ESTIMATORS` (the schema's ``one_of`` list is checked against it).

* :class:`ObserverEstimator`: the generalized-momentum observer
  (:class:`~manip_dynamics.core.observer.MomentumObserver`), no qdd needed; it integrates
  over the samples' stamps, so it restarts when the stamps break (see :meth:`update`).
* :class:`InverseDynamicsEstimator`: tau_meas - tau, tau with qdd from
  ``acceleration_source``; stateless but for its tare
  (:class:`~manip_dynamics.core.observer.ResidualTare`).
"""

from typing import Any
from typing import Callable
from typing import Optional
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from manip_dynamics.core.estimation import external_torques
from manip_dynamics.core.observer import MomentumObserver
from manip_dynamics.core.observer import ResidualTare
from manip_dynamics.core.terms import DynamicsTerms
from manip_dynamics.node.schema import Snapshot

#: Consecutive samples with older stamps after which the clock is taken as reset (the
#: estimators start afresh); fewer are another publisher's and skipped.
OLDER_LIMIT = 10


class TorqueEstimator(Protocol):
    """What the node needs of an external-torque estimator.

    Attributes:
        name: The ``external_torque_estimator`` value that selects it.
        last_restart: Why the last :meth:`update` restarted ('first', 'reset', 'stamp',
            'gap', or the reason given to :meth:`restart`), or None when it did not.
        last_skip: Why the last :meth:`update` left the estimate as it was ('same_stamp',
            'older_stamp'), or None when it did not.
    """

    name: str
    last_restart: Optional[str]
    last_skip: Optional[str]

    def configure(self, params: Snapshot) -> None:
        """Apply a parameter snapshot (gains, gaps); the estimate's state is kept."""

    def update(self, t: float, terms: DynamicsTerms, tau_meas: NDArray[np.float64],
               out: NDArray[np.float64]) -> None:
        """Estimate tau_ext [N·m] for one sample into ``out``.

        Args:
            t: The sample's stamp [s], relative to a fixed origin.
            terms: The sample's terms (B, C, g, friction, external, tau planned).
            tau_meas: Measured joint torques [N·m], joint order.
            out: Written with the estimate (left as it was when the sample is skipped).

        Raises:
            DynamicsError: the estimate cannot be computed for this sample.
        """

    def restart(self, reason: str) -> None:
        """Start afresh at the next sample (a model swap, an error, a pause)."""

    def reset(self) -> str:
        """Tare the estimate (``~/reset_estimator``); return what was reset, as a phrase."""

    def status(self) -> dict[str, Any]:
        """Return the estimator's own /diagnostics values."""


class ObserverEstimator:
    """The momentum observer as a :class:`TorqueEstimator`.

    The observer integrates the momentum balance from one stamp to the next, so the
    stamps decide what it does with a sample (:meth:`update`): a stamp equal to the
    last one is a repeated state and is skipped; an older one is skipped too (a second
    publisher on joint_states with its own clock), unless the stamps keep going back
    (:attr:`OLDER_LIMIT` samples in a row: the clock was reset), which restarts it.

    Args:
        n: Number of joints.
    """

    name = 'momentum_observer'
    OLDER_LIMIT = OLDER_LIMIT

    def __init__(self, n: int) -> None:
        self.observer = MomentumObserver(n, 50.0)
        self.last_restart: Optional[str] = None
        self.last_skip: Optional[str] = None
        self._older = 0

    def configure(self, params: Snapshot) -> None:
        """Take ``observer_gain`` and ``joint_state_timeout`` (the longest integrated gap)."""
        self.observer.gain = params.observer_gain
        self.observer.max_gap = params.joint_state_timeout

    def update(self, t: float, terms: DynamicsTerms, tau_meas: NDArray[np.float64],
               out: NDArray[np.float64]) -> None:
        """Step the observer to stamp ``t``, or skip a repeated or older stamp."""
        observer = self.observer
        last = observer.stamp
        self.last_restart = None
        self.last_skip = None
        if last is not None and t <= last:
            if t == last:
                self.last_skip = 'same_stamp'
                return
            self._older += 1
            if self._older < self.OLDER_LIMIT:
                self.last_skip = 'older_stamp'
                return
        self._older = 0
        observer.update(t, terms.qd, tau_meas, terms.B, terms.C, terms.g, terms.friction,
                        terms.external, out=out)
        self.last_restart = observer.last_restart

    def restart(self, reason: str) -> None:
        """Restart at the next sample: its estimate is 0, integrated from its momentum."""
        self.observer.reset(reason)
        self._older = 0

    def reset(self) -> str:
        """Restart the observer at the next sample with efforts (the tare)."""
        self.restart('reset')
        return ('momentum observer restarts at the next sample with efforts: the estimate '
                'is 0 there and follows the external torques from then on')

    def status(self) -> dict[str, Any]:
        """Return the observer's gain."""
        return {'observer_gain': self.observer.gain}


class InverseDynamicsEstimator:
    """tau_meas - tau (with a tare) as a :class:`TorqueEstimator`.

    Args:
        n: Number of joints.
    """

    name = 'inverse_dynamics'

    def __init__(self, n: int) -> None:
        self.tare = ResidualTare(n)
        self.last_restart: Optional[str] = None
        self.last_skip: Optional[str] = None
        self._residual = np.zeros(n)

    def configure(self, params: Snapshot) -> None:
        """Nothing to configure: qdd comes with the terms (``acceleration_source``)."""

    def update(self, t: float, terms: DynamicsTerms, tau_meas: NDArray[np.float64],
               out: NDArray[np.float64]) -> None:
        """Write tau_meas - tau - bias into ``out``."""
        self.tare.update(external_torques(tau_meas, terms, self._residual), out=out)
        self.last_restart = self.tare.last_restart

    def restart(self, reason: str) -> None:
        """Nothing to restart: each sample's residual stands alone (the tare is kept)."""

    def reset(self) -> str:
        """Store the next sample's residual as the bias (the tare)."""
        self.tare.reset()
        return ('inverse-dynamics estimate: the residual of the next sample with efforts '
                'becomes the bias subtracted from then on')

    def status(self) -> dict[str, Any]:
        """Return the norm of the bias subtracted."""
        return {'inverse_dynamics_bias_norm': float(np.linalg.norm(self.tare.bias))}


#: The estimators by their ``external_torque_estimator`` name.
ESTIMATORS: dict[str, Callable[[int], TorqueEstimator]] = {
    cls.name: cls for cls in (ObserverEstimator, InverseDynamicsEstimator)}
