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


"""External joint torques without qdd: the generalized-momentum observer, and a tare.

The observer of De Luca & Mattone (ICRA 2003; survey: Haddadin, De Luca,
Albu-Schaeffer, IEEE T-RO 2017) rests on the seed's property
Bdot = C + C^T (Bdot - 2C skew). With p = B(q) qd and the model

    B qdd + C qd + F_v qd + F_s sign(qd) + g + J^T h_known = tau - tau_ext,

where tau_ext = J^T h_e is the torque of the UNKNOWN wrench h_e the end
effector exerts on the environment (the package's convention, see
:mod:`manip_dynamics.core.wrench`), the momentum obeys

    pdot = beta - tau_ext,   beta = tau + C^T qd - g - F_v qd - F_s sign(qd) - J^T h_known.

The textbook residual r = K_O [p - p(t0) - int_{t0}^{t} (beta + r) ds] obeys
rdot = K_O (-tau_ext - r): it converges to the torque the environment applies
to the robot, -J^T h_e. :class:`MomentumObserver` returns e = -r, so that

    edot = K_O (tau_ext - e):

a first-order low-pass of the true tau_ext with time constant 1 / K_O [s],
in the same sign as the inverse-dynamics residual
tau_meas - (B qdd + C qd + F + g) that the node publishes otherwise. No qdd
is needed, nor any inverse of B.

Discretisation (samples k = 0, 1, ... with their own stamps t_k, dt_k =
t_k - t_{k-1}; never the wall clock). Over one step the momentum balance
gives the mean external torque exactly from measured quantities,

    m_k = 1/2 (beta_{k-1} + beta_k) dt_k - (p_k - p_{k-1})   (= int tau_ext ds),

with beta integrated by the trapezoidal rule. The observer ODE is then
stepped exactly for an input held at its step mean (an exponential, or
zero-order-hold, integrator):

    e_k = a_k e_{k-1} + (1 - a_k) m_k / dt_k,   a_k = exp(-K_O dt_k).

a_k is in (0, 1) for every K_O dt_k > 0, so the scheme is unconditionally
stable and never rings (unlike trapezoidal stepping of r, whose factor tends
to -1 for large K_O dt). For a constant tau_ext it is exact at every sample,
whatever the step sizes: e(t) = (1 - exp(-K_O (t - t0))) tau_ext, up to the
trapezoidal error of int beta. Order: second in dt (the trapezoid of beta is
O(dt^2) in the mean torque; the held input adds a lag of O(K_O dt^2) times
the rate of change of tau_ext). It is the implicit-in-r integral form above
with the implicit Euler factor 1 / (1 + K_O dt) replaced by exp(-K_O dt).

Inputs the scheme assumes: tau_meas is the torque acting AT the stamp. A
torque held constant over each period and reported at its start (zero-order
hold) is off by half a step: an error of dt/2 times the rate of change of
tau. Exact Coulomb friction F_s sign(qd) flips within a step at every
velocity reversal, and a plant that sticks is not F_s sign(qd) at all; a
smoothed sign (Friction's sign_epsilon, e.g. 0.05 rad/s) errs far less there.

Noise, for choosing K_O: white velocity noise of std s_qd [rad/s] gives an
estimate noise of std about K_O s_qd |B_i,:| on joint i (|B_i,:| the norm of
B's row i; it comes through the momentum difference and does not depend on
the sample rate); white torque noise s_tau gives about s_tau sqrt(K_O dt / 2).
Bandwidth is K_O / (2 pi) [Hz]; 95 % of a step is reached after 3 / K_O [s].

:class:`ResidualTare` is the "tare" of the inverse-dynamics estimate: after a
reset, the residual of the next sample becomes a bias subtracted from then on.
"""

import math
from typing import NoReturn
from typing import Optional

import numpy as np
from numpy.typing import NDArray

from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.errors import NonFiniteError
from manip_dynamics.core.values import number

#: Why the observer restarted at the last update (``last_restart``), or None.
RESTART_REASONS = ('first', 'reset', 'stamp', 'gap')


def _positive(name: str, value: float, expected: str, allow_inf: bool = False) -> float:
    return number(name, value, expected, lambda x: x > 0.0, allow_inf)


def _count(n: int) -> int:
    try:
        ok = int(n) == n and n >= 1
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InvalidParameterError('n (number of joints)', n, 'must be an integer >= 1')
    return int(n)


class MomentumObserver:
    """Generalized-momentum observer of the external joint torques J^T h_e.

    Feed it every sample that carries measured efforts, in stamp order, with
    the model's terms at that sample; it returns the estimate of
    tau_ext = J^T h_e [N·m] (see the module docstring for the sign and the
    discretisation). It allocates nothing per update when ``out`` is given.

    Restarts (the estimate is 0 at that sample and the integration starts
    again from its momentum): the first sample, the first sample after
    :meth:`reset`, a stamp that does not increase, and a gap between stamps
    longer than ``max_gap``. ``last_restart`` says which, for the last update.

    Args:
        n: Number of joints.
        gain: Observer gain K_O [1/s], > 0 (time constant 1 / K_O).
        max_gap: Longest step between stamps that is integrated [s], > 0;
            ``math.inf`` for no limit (e.g. the node's joint_state_timeout).

    Attributes:
        last_restart: 'first', 'reset' (or the reason given to
            :meth:`reset`), 'stamp', 'gap', or None when the last update
            integrated normally.
        stamp: Stamp of the last sample [s], or None before the first one
            (and after :meth:`reset`).
        dt: Step of the last update [s] (0.0 when it restarted).
    """

    __slots__ = ('n', '_gain', '_max_gap', '_pending', 'last_restart', 'stamp', 'dt',
                 '_e', '_p', '_p_new', '_beta', '_beta_new', '_m', '_shape', '_matrix')

    def __init__(self, n: int, gain: float, max_gap: float = math.inf) -> None:
        self.n = _count(n)
        self.gain = gain
        self.max_gap = max_gap
        self._shape = (self.n,)
        self._matrix = (self.n, self.n)
        self._e = np.zeros(self.n)
        self._p = np.zeros(self.n)
        self._p_new = np.zeros(self.n)
        self._beta = np.zeros(self.n)
        self._beta_new = np.zeros(self.n)
        self._m = np.zeros(self.n)
        self.stamp: Optional[float] = None
        self.dt = 0.0
        self.last_restart: Optional[str] = None
        self._pending = 'first'

    @property
    def gain(self) -> float:
        """Observer gain K_O [1/s]; setting it keeps the state (the next steps use it)."""
        return self._gain

    @gain.setter
    def gain(self, value: float) -> None:
        self._gain = _positive('observer_gain', value, 'must be a finite gain > 0 [1/s]')

    @property
    def max_gap(self) -> float:
        """Longest integrated step between stamps [s]; a longer gap restarts."""
        return self._max_gap

    @max_gap.setter
    def max_gap(self, value: float) -> None:
        self._max_gap = _positive('max_gap', value, 'must be > 0 [s] (inf: no limit)',
                                  allow_inf=True)

    @property
    def estimate(self) -> NDArray[np.float64]:
        """The last estimate of tau_ext [N·m] (a copy; zeros before the first update)."""
        return self._e.copy()

    def reset(self, reason: str = 'reset') -> None:
        """Restart at the next update: its estimate is 0, from its own momentum on.

        Args:
            reason: What ``last_restart`` reports for that update (e.g. 'model'
                when the node swaps the model).
        """
        self._pending = str(reason)
        self.stamp = None

    def update(self, t: float, qd: NDArray[np.float64], tau_meas: NDArray[np.float64],
               B: NDArray[np.float64], C: NDArray[np.float64], g: NDArray[np.float64],
               friction: Optional[NDArray[np.float64]] = None,
               external_known: Optional[NDArray[np.float64]] = None,
               out: Optional[NDArray[np.float64]] = None) -> NDArray[np.float64]:
        """Feed one sample; return the estimate of tau_ext = J^T h_e [N·m].

        Args:
            t: The sample's stamp [s] (header stamp, not the wall clock).
            qd: Joint velocities [rad/s], shape (n,).
            tau_meas: Measured joint torques [N·m], shape (n,).
            B: Inertia matrix B(q) [kg·m^2], shape (n, n).
            C: Coriolis matrix C(q, qd) [kg·m^2/s], shape (n, n) (Christoffel
                symbols, so that Bdot = C + C^T).
            g: Gravity torques g(q) [N·m], shape (n,).
            friction: F_v qd + F_s sign(qd) [N·m], shape (n,) (None: zeros).
            external_known: J^T h_known [N·m] of the KNOWN wrench (part of the
                model, so not estimated again), shape (n,) (None: zeros).
            out: Optional float64 array of shape (n,) to write the estimate into.

        Returns:
            ``out``, or a new array.

        Raises:
            DimensionError: an array of the wrong shape.
            NonFiniteError: a NaN or Inf stamp or input (the state is then unchanged).
        """
        t = float(t)
        if not math.isfinite(t):
            raise NonFiniteError('t (sample stamp)')
        shape = self._shape
        for what, vector in (('qd', qd), ('tau_meas', tau_meas), ('g', g),
                             ('friction', friction), ('external_known', external_known)):
            if vector is not None and np.shape(vector) != shape:
                raise DimensionError(what, np.shape(vector), shape)
        for what, matrix in (('B', B), ('C', C)):
            if np.shape(matrix) != self._matrix:
                raise DimensionError(what, np.shape(matrix), self._matrix)
        p_new = np.dot(B, qd, out=self._p_new)
        beta = np.dot(qd, C, out=self._beta_new)  # C^T qd
        beta += tau_meas
        beta -= g
        if friction is not None:
            beta -= friction
        if external_known is not None:
            beta -= external_known
        # A NaN or Inf anywhere reaches p or beta; the exact check runs only then.
        if not math.isfinite(float(p_new.sum()) + float(beta.sum())):
            self._raise_non_finite(qd, tau_meas, B, C, g, friction, external_known)
        restart = None
        last = self.stamp
        if last is None:
            restart = self._pending
        elif not t > last:
            restart = 'stamp'
        elif t - last > self._max_gap:
            restart = 'gap'
        e = self._e
        if last is None or restart is not None:
            e.fill(0.0)
            self.dt = 0.0
        else:
            dt = t - last
            x = self._gain * dt
            m = np.add(self._beta, beta, out=self._m)
            m *= 0.5 * dt
            m -= p_new
            m += self._p
            # (1 - exp(-x)) / dt without cancellation for small x.
            m *= -math.expm1(-x) / dt
            if not math.isfinite(float(m.sum())):
                raise NonFiniteError('momentum observer step (the momentum change overflowed)')
            e *= math.exp(-x)
            e += m
            self.dt = dt
        self._p, self._p_new = p_new, self._p
        self._beta, self._beta_new = beta, self._beta
        self.stamp = t
        self.last_restart = restart
        if out is None:
            return e.copy()
        out[:] = e
        return out

    @staticmethod
    def _raise_non_finite(qd: NDArray[np.float64], tau_meas: NDArray[np.float64],
                          B: NDArray[np.float64], C: NDArray[np.float64],
                          g: NDArray[np.float64], friction: Optional[NDArray[np.float64]],
                          external_known: Optional[NDArray[np.float64]]) -> NoReturn:
        for what, x in (('qd', qd), ('tau_meas', tau_meas), ('B', B), ('C', C), ('g', g),
                        ('friction', friction), ('external_known', external_known)):
            if x is None:
                continue
            bad = np.flatnonzero(~np.isfinite(np.asarray(x, dtype=float)))
            if bad.size:
                raise NonFiniteError(what, int(bad[0]))
        raise NonFiniteError('momentum observer (B qd or beta overflowed)')


class ResidualTare:
    """The tare of the inverse-dynamics estimate: subtract a bias stored on reset.

    After :meth:`reset`, the next :meth:`update` stores its residual as the bias
    (so it returns zeros); every later update returns residual - bias. Before
    any reset the bias is zero.

    Args:
        n: Number of joints.

    Attributes:
        bias: The stored bias [N·m] (zeros until a reset).
        last_restart: 'reset' when the last update stored the bias, else None.
    """

    __slots__ = ('n', 'bias', 'last_restart', '_pending')

    def __init__(self, n: int) -> None:
        self.n = _count(n)
        self.bias = np.zeros(self.n)
        self.last_restart: Optional[str] = None
        self._pending = False

    def reset(self) -> None:
        """Store the next residual as the bias."""
        self._pending = True

    def clear(self) -> None:
        """Forget the bias (and a pending reset)."""
        self.bias.fill(0.0)
        self._pending = False

    def update(self, residual: NDArray[np.float64],
               out: Optional[NDArray[np.float64]] = None) -> NDArray[np.float64]:
        """Return residual - bias [N·m] (``out`` filled, or a new array).

        Raises:
            DimensionError: residual of the wrong length.
            NonFiniteError: a NaN or Inf residual (the bias is then unchanged).
        """
        if np.shape(residual) != (self.n,):
            raise DimensionError('residual', np.shape(residual), (self.n,))
        if not math.isfinite(float(np.sum(residual))):
            bad = np.flatnonzero(~np.isfinite(np.asarray(residual, dtype=float)))
            raise NonFiniteError('residual', int(bad[0]) if bad.size else None)
        self.last_restart = None
        if self._pending:
            self.bias[:] = residual
            self._pending = False
            self.last_restart = 'reset'
        if out is None:
            return np.subtract(residual, self.bias)
        np.subtract(residual, self.bias, out=out)
        return out
