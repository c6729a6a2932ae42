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

"""Payload mass and CoM from the external-torque residual of quasi-static samples.

A payload of mass m whose CoM sits at c (end-effector frame) is at
p_c = p_ee + R_ee c in the base. Its potential is U = -m g0^T p_c, so it adds
the gravity torques

    g_p(q) = dU/dq = -J_c(q)^T m g0,    J_c = J_P - S(R_ee c) J_O,
           = -J_P^T g0 m + J_O^T S(g0) R_ee (m c) = Y(q) phi,   (payload_regressor)

with J_P, J_O the linear and angular rows of the end-effector Jacobian in
base axes, S(v) the skew matrix of v (S(v) w = v x w) and phi = [m, m cx,
m cy, m cz]: linear in phi. With the model carrying a configured payload
phi0, the residual of a still arm tau_meas - g(q) is Y(q) (phi_true - phi0),
so a least-squares fit of phi1 over several poses gives the payload to
configure, phi = phi0 + phi1: m = m0 + m1, c = (m0 c0 + m1 c1) / m.

Only the components of c across gravity enter one pose (the moment is
c x m g0), so the fit needs poses whose gravity directions, seen in the
end-effector frame, differ: rotating about the vertical adds nothing.
The inertia does not enter static torques and is not estimated.

An arm that has just arrived at a pose is still settling: its velocity decays
but does not vanish, and over a short hold the mean of B qdd is not small next to
the payload's torques. Over a stretch of still samples from t0 to t1 that mean is
B (qd(t1) - qd(t0)) / (t1 - t0) whatever qdd did in between, so each pose's mean
residual is corrected by it, less the B qdd that the residual's model already took
out. The velocities at the two ends are read from the positions (the change of the
mean q between the first two bins of the stretch, and between the last two), which
encoders measure far more finely than velocities; the residual is averaged over the
same span, from the middle of the first pair of bins to the middle of the last. B is
the model's at the pose, plus, once a first fit has found the payload, that payload
as a point mass at its CoM: its share of the settling's inertial torque. What is
left is the payload's rotational inertia times the small accelerations that the
stillness tolerances admit.
"""

import collections
import dataclasses
import math
from typing import Any
from typing import Deque
from typing import Dict
from typing import List
from typing import Mapping
from typing import Optional
from typing import Sequence
from typing import Tuple
from typing import TYPE_CHECKING
from typing import Union

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray

from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import NonFiniteError
from manip_dynamics.core.payload import Payload
from manip_dynamics.core.payload import payload_regressor
from manip_dynamics.core.payload import PayloadValues
from manip_dynamics.core.payload import validate_payload
from manip_dynamics.core.payload import ZERO_INERTIA
from manip_dynamics.core.values import number

if TYPE_CHECKING:
    from manip_dynamics.core.model import DynamicsModel

#: Quasi-static samples of one pose are summed in bins of at most this duration [s];
#: the window drops whole bins, so it may drop up to this much of its oldest data.
#: The mean positions of a still stretch's first two and last two bins give its
#: velocities at both ends (see the module doc): bins long enough to average the
#: position noise, short next to a hold.
BIN_DURATION = 0.05
#: At most this many poses are listed, with how long each was still, in a refusal.
LISTED_POSES = 12
#: A total mass below this [kg] (or within 3 standard deviations of 0) is no payload.
MASS_RESOLUTION = 1e-3
#: Default largest condition number of the column-scaled regressor (see the tests).
MAX_CONDITION = 100.0
PARAMETER_NAMES = ('mass', 'mass·com.x', 'mass·com.y', 'mass·com.z')

#: A payload the residual was computed with: (mass, com) or (mass, com, inertia).
ConfiguredPayload = Union[Tuple[float, ArrayLike], PayloadValues]


@dataclasses.dataclass
class PayloadEstimate:
    """The outcome of :meth:`PayloadEstimator.estimate`.

    Attributes:
        success: Whether the data determined the fit; if not, ``message`` says
            what is missing and the numbers below are NaN where not computed.
        message: One line for a user: the values, or what is missing.
        mass: Payload mass to configure [kg] (configured + residual).
        com: Its CoM in the end-effector frame [m].
        inertia: Zeros: not observable from static poses [kg·m^2].
        mass_std: Standard deviation of ``mass`` from the fit [kg].
        com_std: Standard deviations of ``com`` [m].
        added_mass: m1, the mass the residual adds to the configured payload [kg].
        added_moment: m1 c1, the first moment it adds [kg·m].
        residual_rms: RMS of the fit's residual over pose-averaged torques [N·m].
        samples: Quasi-static samples in the window.
        poses: Poses held long enough, fitted as one average each.
        still: How long each pose seen in the window was still [s], in order.
        orientations: Distinct end-effector orientations among them.
        condition: Condition number of the column-scaled regressor.
    """

    success: bool
    message: str
    mass: float = math.nan
    com: Tuple[float, float, float] = (math.nan,) * 3
    inertia: Tuple[float, float, float, float, float, float] = ZERO_INERTIA
    mass_std: float = math.nan
    com_std: Tuple[float, float, float] = (math.nan,) * 3
    added_mass: float = math.nan
    added_moment: Tuple[float, float, float] = (math.nan,) * 3
    residual_rms: float = math.nan
    samples: int = 0
    poses: int = 0
    orientations: int = 0
    condition: float = math.nan
    still: Tuple[float, ...] = ()

    @property
    def payload(self) -> Optional[Payload]:
        """The payload to configure, or None when the fit failed."""
        if not self.success:
            return None
        return Payload(self.mass, self.com, self.inertia)


def _positive(name: str, value: float) -> float:
    return number(f'payload_estimation.{name}', value, 'must be finite and > 0',
                  lambda x: x > 0.0)


class _Bin:
    """Sums of the still samples of one pose and one still stretch, over <= BIN_DURATION."""

    __slots__ = ('pose', 'stretch', 't_first', 't_last', 'count', 't', 'q', 'r', 'qdd')

    def __init__(self, pose: int, stretch: int, t: float, q: NDArray[np.float64],
                 r: NDArray[np.float64], qdd: NDArray[np.float64]) -> None:
        self.pose = pose
        self.stretch = stretch
        self.t_first = self.t_last = self.t = t
        self.count = 1
        self.q, self.r, self.qdd = q.copy(), r.copy(), qdd.copy()

    def add(self, t: float, q: NDArray[np.float64], r: NDArray[np.float64],
            qdd: NDArray[np.float64]) -> None:
        self.t_last = t
        self.count += 1
        self.t += t
        self.q += q
        self.r += r
        self.qdd += qdd


@dataclasses.dataclass
class _Pose:
    """One pose of the window, its still stretches averaged (see PayloadEstimator._poses).

    Attributes:
        count: Samples.
        still: How long it was still [s].
        q: Mean position.
        r: Mean residual [N·m].
        qdd_model: Mean of the qdd the residual's model used.
        qdd: Mean qdd of the arm, from the velocities at the stretches' ends.
    """

    count: int
    still: float
    q: NDArray[np.float64]
    r: NDArray[np.float64]
    qdd_model: NDArray[np.float64]
    qdd: NDArray[np.float64]

    def static(self, B: NDArray[np.float64],
               B_added: Optional[NDArray[np.float64]] = None) -> NDArray[np.float64]:
        """Return the mean residual less the inertial torque of the mean qdd [N·m].

        Args:
            B: The residual model's inertia at ``q``.
            B_added: What the payload still to be found adds to it, if known.
        """
        r = self.r + B @ (self.qdd_model - self.qdd)
        return r if B_added is None else r - B_added @ self.qdd


class PayloadEstimator:
    """Collects quasi-static samples and fits the payload their torque residual reveals.

    Feed it every sample with :meth:`add` (moving ones are judged and
    skipped), then call :meth:`estimate`; :meth:`reset` forgets everything.
    Quasi-static samples are averaged per pose (consecutive samples within
    ``pose_tol`` of the pose's first one), and every pose weighs the same in
    the fit, so a long-held pose does not dominate and noise averages out.
    Each pose's mean is corrected for the settling of the arm (see the module doc).

    Args:
        model: The DynamicsModel the residual was computed with: :meth:`estimate`
            uses its kinematics, inertia, gravity and configured payload (call it from
            the thread that uses the model, like every model call).
        window: Only samples stamped at most this long before the newest stamp are
            fitted [s] (to within :data:`BIN_DURATION`, never older).
        qd_tol: A sample is quasi-static when every |qd_i| <= qd_tol [rad/s or m/s]
            (above a still arm's velocity noise, ~1e-3; Coriolis torques negligible),
        qdd_tol: ... and every |qdd_i| <= qdd_tol [rad/s^2 or m/s^2], qdd being the change
            of qd since the newest sample at least ``accel_span`` older, over that time.
            The settling correction takes out the inertial torque of what is left, up to
            the payload's rotational inertia, which no static pose reveals.
        accel_span: [s] Over it qd may change by qdd_tol x accel_span (0.01 rad/s with
            the defaults), far more than 1e-3 rad/s of velocity noise makes it change, at
            any rate; streams slower than 1 / accel_span use the previous sample. A still
            sample is used once the samples of the next ``accel_span`` are still too, so
            that qd changes little both before and after it: the start of a motion is
            dropped (and the newest ``accel_span`` of samples waits).
        max_gap: [s] A sample with no earlier sample within this time is not judged
            (and not used): qd differenced over a long gap says nothing of qdd.
        pose_tol: [rad or m] Pose averaging tolerance, per joint.
        min_pose_duration: [s] A pose is fitted when it was still for at least this
            long (its still stretches added up).
        min_samples: Quasi-static samples needed in the window.
        min_orientations: Distinct end-effector orientations needed among the poses.
        orientation_angle: [deg] Two poses' orientations are distinct when the
            gravity directions in end-effector axes differ by at least this angle
            (only that direction changes what the payload does to the torques).
        max_condition: Largest condition number accepted for the column-scaled
            regressor (the fit is refused above it: the poses do not determine it).
    """

    def __init__(self, model: 'DynamicsModel', window: float = 120.0, qd_tol: float = 0.02,
                 qdd_tol: float = 0.2, accel_span: float = 0.05, max_gap: float = 1.0,
                 pose_tol: float = 0.02, min_pose_duration: float = 0.2, min_samples: int = 10,
                 min_orientations: int = 3, orientation_angle: float = 20.0,
                 max_condition: float = MAX_CONDITION) -> None:
        self.model = model
        self.window = _positive('window', window)
        self.qd_tol = _positive('qd_tol', qd_tol)
        self.qdd_tol = _positive('qdd_tol', qdd_tol)
        self.accel_span = _positive('accel_span', accel_span)
        self.max_gap = _positive('max_gap', max_gap)
        self.pose_tol = _positive('pose_tol', pose_tol)
        self.min_pose_duration = _positive('min_pose_duration', min_pose_duration)
        self.min_samples = int(_positive('min_samples', min_samples))
        self.min_orientations = int(_positive('min_orientations', min_orientations))
        self.orientation_angle = _positive('orientation_angle', orientation_angle)
        self.max_condition = _positive('max_condition', max_condition)
        self._n = model.n
        self._no_qdd = np.zeros(self._n)
        self.reset()

    def reset(self) -> None:
        """Forget every sample (call it when the payload or model changes, and per estimate)."""
        # (t, q, qd or None): judging qdd
        self._history: Deque[Tuple[float, NDArray[np.float64], Optional[NDArray[np.float64]]]] = \
            collections.deque()
        # (t, q, r, qdd) still, to be confirmed
        self._pending: Deque[Tuple[float, NDArray[np.float64], NDArray[np.float64],
                                   NDArray[np.float64]]] = collections.deque()
        self._bins: Deque[_Bin] = collections.deque()  # in stamp order
        self._pose = -1
        self._pose_q: Optional[NDArray[np.float64]] = None
        self._stretch = 0                     # counts the interruptions of stillness
        self._last: Optional[float] = None
        self.received = 0
        self.moving = 0

    def _vector(self, x: ArrayLike, what: str) -> NDArray[np.float64]:
        x = np.array(x, dtype=float).reshape(-1)  # a copy: callers reuse their buffers
        if x.size != self._n:
            raise DimensionError(what, x.size, self._n)
        if not np.isfinite(x).all():
            raise NonFiniteError(what, int(np.flatnonzero(~np.isfinite(x))[0]),
                                 self.model.joint_names)
        return x

    def add(self, t: float, q: ArrayLike, qd: Optional[ArrayLike], tau_residual: ArrayLike,
            qdd: Optional[ArrayLike] = None) -> bool:
        """Add one sample; return whether it is judged quasi-static.

        A quasi-static sample is kept, and used once the next ``accel_span``
        seconds of samples are quasi-static too.

        Args:
            t: Sample stamp [s] (header stamp). A stamp earlier than the previous
                sample's (a clock jump) resets the estimator first.
            q: Joint positions [rad or m], model joint order.
            qd: Joint velocities, or None to difference q instead.
            tau_residual: tau_meas - (B qdd + C qd + F_v qd + F_s sign(qd) + g) of the
                model with its configured payload [N·m]: the package's tau_ext.
            qdd: The accelerations in that residual's B qdd [rad/s^2 or m/s^2]
                (default zeros: acceleration_source zero).

        Raises:
            DynamicsError: wrong length or non-finite input (nothing is added).
        """
        t = float(t)
        if not math.isfinite(t):
            raise NonFiniteError('sample stamp')
        q = self._vector(q, 'q')
        r = self._vector(tau_residual, 'tau_residual')
        if qd is not None:
            qd = self._vector(qd, 'qd')
        a = self._no_qdd if qdd is None else self._vector(qdd, 'qdd')
        if self._last is not None and t < self._last:
            self.reset()
        self._last = t
        self.received += 1
        still = self._judge(t, q, qd)
        pending = self._pending
        if still:
            pending.append((t, q, r, a))
            settled = t - self.accel_span
            while pending and pending[0][0] <= settled:
                self._keep(*pending.popleft())
        else:
            self.moving += 1 + len(pending)
            pending.clear()
            self._stretch += 1
        cutoff = t - self.window
        while self._bins and self._bins[0].t_last < cutoff:
            self._bins.popleft()
        return still

    def _judge(self, t: float, q: NDArray[np.float64], qd: Optional[NDArray[np.float64]]) -> bool:
        history = self._history
        reach = t - self.accel_span
        while len(history) >= 2 and history[1][0] <= reach:
            history.popleft()
        ref = None
        if history and history[0][0] <= reach and t - history[0][0] <= self.max_gap:
            ref = history[0]
        if qd is None and ref is not None:
            qd = (q - ref[1]) / (t - ref[0])
        history.append((t, q, qd))
        if ref is None or qd is None or ref[2] is None:
            return False
        if np.max(np.abs(qd)) > self.qd_tol:
            return False
        return np.max(np.abs(qd - ref[2])) <= self.qdd_tol * (t - ref[0])

    def _keep(self, t: float, q: NDArray[np.float64], r: NDArray[np.float64],
              a: NDArray[np.float64]) -> None:
        if self._pose_q is None or np.max(np.abs(q - self._pose_q)) > self.pose_tol:
            self._pose += 1
            self._pose_q = q
        last = self._bins[-1] if self._bins else None
        if (last is None or last.pose != self._pose or last.stretch != self._stretch
                or t - last.t_first >= BIN_DURATION):
            self._bins.append(_Bin(self._pose, self._stretch, t, q, r, a))
        else:
            last.add(t, q, r, a)

    def _poses(self) -> Tuple[int, List[_Pose]]:
        """Return (samples, [_Pose]) of the window, in the order the poses were held.

        In each still stretch of bins 0..K (K >= 2) with mean stamps t_k, the mean
        velocity between bins k and k+1 is (q_k+1 - q_k) / (t_k+1 - t_k), that of the
        arm at the middle of the two; from the first such middle to the last, qdd
        integrates to the last of these velocities less the first, and the residual
        and the model's qdd integrate as bins 1..K-1, each over half the time from its
        neighbour before to its neighbour after. A pose adds up its stretches.
        """
        if self._last is None:
            return 0, []
        cutoff = self._last - self.window
        stretches: Dict[Tuple[int, int], List[_Bin]] = {}
        samples = 0
        for b in self._bins:
            if b.t_first < cutoff:
                continue
            samples += b.count
            stretches.setdefault((b.pose, b.stretch), []).append(b)
        poses: Dict[int, List[Any]] = {}
        n = self._n
        for (pose, _), bins in stretches.items():
            # count, still [s], sums of q, r and model qdd; then the time [s] and the
            # integrals of r, model qdd and qdd over it
            p = poses.setdefault(pose, [0, 0.0, np.zeros(n), np.zeros(n), np.zeros(n), 0.0,
                                        np.zeros(n), np.zeros(n), np.zeros(n)])
            p[1] += bins[-1].t_last - bins[0].t_first
            for b in bins:
                p[0] += b.count
                p[2] += b.q
                p[3] += b.r
                p[4] += b.qdd
            if len(bins) < 3:
                continue
            t = [b.t / b.count for b in bins]
            for k in range(1, len(bins) - 1):
                dt = 0.5 * (t[k + 1] - t[k - 1])
                p[5] += dt
                p[6] += dt / bins[k].count * bins[k].r
                p[7] += dt / bins[k].count * bins[k].qdd
            first, second, last, before = bins[0], bins[1], bins[-1], bins[-2]
            p[8] += ((last.q / last.count - before.q / before.count) / (t[-1] - t[-2])
                     - (second.q / second.count - first.q / first.count) / (t[1] - t[0]))
        out = []
        for count, still, sq, sr, sa, span, ir, ia, iqdd in poses.values():
            if span > 0.0:
                out.append(_Pose(count, still, sq / count, ir / span, ia / span, iqdd / span))
            else:  # no stretch of 3 bins: no settling seen, the plain means
                out.append(_Pose(count, still, sq / count, sr / count, sa / count,
                                 np.zeros(n)))
        return samples, out

    def _still_list(self, poses: Sequence[_Pose]) -> str:
        """Return how long each pose was still, and how long it needed to be, as text."""
        listed = ', '.join(f'{p.still:.2f}' for p in poses[:LISTED_POSES])
        if len(poses) > LISTED_POSES:
            listed += f' and {len(poses) - LISTED_POSES} more'
        return (f'still per pose {listed} s; a pose needs >= {self.min_pose_duration:g} s '
                f'of samples with |qd| <= {self.qd_tol:g} and |qdd| <= {self.qdd_tol:g} '
                f'({self.accel_span:g} s before and after each)')

    def estimate(self, configured: Optional[ConfiguredPayload] = None) -> PayloadEstimate:
        """Fit the payload the quasi-static samples in the window reveal.

        Args:
            configured: The payload the residual was computed with, as
                (mass, com[, inertia]); default: the model's ``payload``.

        Returns:
            A :class:`PayloadEstimate`: on success the payload to configure
            (configured + what the residual adds, inertia zeros); otherwise
            success False and a message saying what is missing.
        """
        model = self.model
        m0, c0 = (model.payload if configured is None else validate_payload(*configured))[:2]
        g0 = model.gravity
        if not np.linalg.norm(g0) > 0.0:
            return PayloadEstimate(False, 'gravity is zero: static torques carry no payload')
        samples, poses = self._poses()
        still = tuple(p.still for p in poses)
        if samples < self.min_samples:
            listed = f'; {self._still_list(poses)}' if poses else ''
            return PayloadEstimate(
                False, f'too few quasi-static samples: {samples} in the last {self.window:g} s '
                f'of sample stamps, need {self.min_samples} ({self.moving} of {self.received} '
                f'samples since the reset were moving: |qd| > {self.qd_tol:g} or |qdd| > '
                f'{self.qdd_tol:g}{listed}); hold the arm still in each orientation',
                samples=samples, still=still)
        held = [p for p in poses if p.count >= 2 and p.still >= self.min_pose_duration]
        directions: List[NDArray[np.float64]] = []
        rows: List[NDArray[np.float64]] = []
        B: List[NDArray[np.float64]] = []
        for p in held:
            rows.append(payload_regressor(model, p.q))
            B.append(model.inertia(p.q))
            R, _ = model.frame_placement(p.q, model.end_effector_frame)
            directions.append(R.T @ g0 / np.linalg.norm(g0))
        distinct = _distinct(directions, math.radians(self.orientation_angle))
        counts: Dict[str, Any] = dict(samples=samples, poses=len(held), orientations=distinct,
                                      still=still)
        if distinct < self.min_orientations:
            return PayloadEstimate(
                False, f'{distinct} distinct end-effector orientations of the '
                f'{self.min_orientations} needed (among {len(held)} poses held still >= '
                f'{self.min_pose_duration:g} s; orientations differ when gravity seen from '
                f'the end effector turns by >= {self.orientation_angle:g} deg, so turning '
                f'about the vertical does not count; {self._still_list(poses)}): tilt the '
                'end effector into more orientations and hold each', **counts)
        Y = np.vstack(rows)
        r = np.concatenate([p.static(b) for p, b in zip(held, B)])
        phi1, cov, rms, condition, weakest = _least_squares(Y, r)
        if not condition <= self.max_condition:
            return PayloadEstimate(
                False, f'the poses do not determine the fit: condition number '
                f'{condition:.3g} > {self.max_condition:g} (least determined: {weakest}); '
                'tilt the end effector further between orientations', condition=condition,
                **counts)
        phi0 = np.concatenate(([m0], m0 * np.asarray(c0)))
        phi = phi0 + phi1
        if phi[0] > MASS_RESOLUTION:
            # Once more with the inertia the fitted payload adds, as a point mass: its
            # share of the settling's inertial torque, which B of the model lacks.
            r = np.concatenate([p.static(b, _added_inertia(model, p.q, phi, phi0))
                                for p, b in zip(held, B)])
            phi1, cov, rms, condition, weakest = _least_squares(Y, r)
            phi = phi0 + phi1
        m = float(phi[0])
        m_std = float(math.sqrt(cov[0, 0]))
        mx, my, mz = (float(v) for v in phi1[1:])
        common: Dict[str, Any] = dict(added_mass=float(phi1[0]), added_moment=(mx, my, mz),
                                      residual_rms=rms, condition=condition, mass_std=m_std,
                                      **counts)
        floor = max(MASS_RESOLUTION, 3.0 * m_std) if math.isfinite(m_std) else MASS_RESOLUTION
        if m < -floor:
            return PayloadEstimate(
                False, f'the residual implies a total payload mass of {m:.4g} ± {m_std:.2g} '
                'kg < 0: the model is heavier than the arm (check the configured payload, '
                "the URDF's masses and the efforts' sign)", **common)
        if m <= floor:
            return PayloadEstimate(
                True, f'no payload: mass {m:.4g} ± {m_std:.2g} kg is zero within '
                f'{floor:.2g} kg ({_quality(common)})', mass=0.0, com=(0.0, 0.0, 0.0),
                com_std=(math.nan,) * 3, **common)
        c = phi[1:] / m
        G = np.hstack([-c[:, None] / m, np.eye(3) / m])
        c_std = np.sqrt(np.maximum(np.diag(G @ cov @ G.T), 0.0))
        text = (f'payload: mass {m:.4f} kg (± {m_std:.2g}), com [{c[0]:.4f}, {c[1]:.4f}, '
                f'{c[2]:.4f}] m (± [{c_std[0]:.2g}, {c_std[1]:.2g}, {c_std[2]:.2g}]) in '
                f'{model.end_effector_frame}, inertia not estimated (zeros); '
                f'{_quality(common)}')
        x, y, z = (float(v) for v in c)
        x_std, y_std, z_std = (float(v) for v in c_std)
        return PayloadEstimate(True, text, mass=m, com=(x, y, z),
                               com_std=(x_std, y_std, z_std), **common)


def _added_inertia(model: 'DynamicsModel', q: NDArray[np.float64], phi: NDArray[np.float64],
                   phi0: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return B(q) of the point mass phi less that of phi0 ([m, m c], m > 0) [kg·m^2].

    The velocity of the point c of the end effector is J_c qd, J_c = J_P - S(R c) J_O,
    so a point mass m there adds m J_c^T J_c to B.
    """
    J = model.jacobian(q)
    R, _ = model.frame_placement(q, model.end_effector_frame)
    B = np.zeros((model.n, model.n))
    for sign, (m, *mc) in ((1.0, phi), (-1.0, phi0)):
        if m > 0.0:
            x, y, z = R @ (np.asarray(mc) / m)
            S = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
            J_c = J[:3] - S @ J[3:]
            B += sign * m * (J_c.T @ J_c)
    return B


def _least_squares(Y: NDArray[np.float64], r: NDArray[np.float64]) \
        -> Tuple[NDArray[np.float64], NDArray[np.float64], float, float, str]:
    """Fit phi1 to r = Y phi1; return (phi1, covariance, RMS, condition, weakest name).

    Columns are scaled by units, the mass column alone and the three m·c
    columns together, so that a badly excited CoM direction shows in the
    condition number. The covariance is the residual variance times (Y^T Y)^-1
    (NaN without degrees of freedom); not computed (NaN) when ill-conditioned.
    """
    norms = np.linalg.norm(Y, axis=0)
    scale = np.array([norms[0]] + [math.sqrt(np.mean(norms[1:] ** 2))] * 3)
    scale[scale == 0.0] = 1.0
    U, sigma, Vt = np.linalg.svd(Y / scale, full_matrices=False)
    condition = math.inf if sigma[-1] == 0.0 else float(sigma[0] / sigma[-1])
    weakest = PARAMETER_NAMES[int(np.argmax(np.abs(Vt[-1])))]
    if not condition < math.inf:
        return np.full(4, np.nan), np.full((4, 4), np.nan), math.nan, condition, weakest
    phi1 = (Vt.T @ ((U.T @ r) / sigma)) / scale
    error = r - Y @ phi1
    dof = r.size - 4
    variance = float(error @ error) / dof if dof > 0 else math.nan
    cov = variance * ((Vt.T / sigma ** 2) @ Vt) / np.outer(scale, scale)
    return phi1, cov, float(np.sqrt(np.mean(error ** 2))), condition, weakest


def _quality(values: Mapping[str, Any]) -> str:
    return (f"fit over {values['poses']} poses ({values['orientations']} distinct "
            f"orientations, {values['samples']} samples), residual RMS "
            f"{values['residual_rms']:.3g} N·m, condition {values['condition']:.3g}")


def _distinct(directions: Sequence[NDArray[np.float64]], angle: float) -> int:
    """Count directions (unit vectors) differing pairwise by >= angle [rad], greedily."""
    kept: List[NDArray[np.float64]] = []
    limit = math.cos(angle)
    for d in directions:
        if all(float(d @ k) < limit for k in kept):
            kept.append(d)
    return len(kept)
