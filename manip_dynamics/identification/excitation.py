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


"""Excitation trajectories for identification: finite Fourier series, and their files.

Each joint follows a finite Fourier series of base frequency w = 2 pi / period about
the start pose q0 (Swevers, Ganseman, Tukel, De Schutter, Van Brussel, "Optimal robot
excitation and identification", IEEE T-RA 1997):

    q_i(t) = q0_i + sum_{k=1..K} [a_ik sin(k w t) - b_ik (cos(k w t) - 1)] / (k w),

so that q(0) = q0, and the coefficients are kept in the subspace where
qd(0) = sum_k a_ik = 0, qdd(0) = w sum_k k b_ik = 0 and the jerk
-w^2 sum_k k^2 a_ik = 0: the motion starts at rest at q0 without a jump of
acceleration or jerk and, being periodic, ends at rest there after a whole number of
periods. Repeating a period averages the noise out.

:func:`optimise` chooses the coefficients so that the condition number of the
column-scaled base regressor over one period (the measure the fit reports,
:func:`~manip_dynamics.identification.fit.condition_of`) is small: random starts, then
SciPy's L-BFGS-B. Each candidate is first scaled joint by joint to just fit the
position limits (less a margin), the velocity and the acceleration limits; the
effort limits are a penalty during the search and a final uniform shrink, and
:func:`check` verifies the result on a dense grid with the model's torques.

A trajectory is written as a trajectory_msgs/JointTrajectory in YAML (the form
``ros2 topic pub`` takes; :func:`trajectory_yaml`), sampled at a fixed rate with
positions, velocities and accelerations; :func:`read_trajectory` reads such a file
back as a quintic (position, velocity and acceleration matching) piecewise polynomial
(SciPy's ``BPoly.from_derivatives``), which is what a joint_trajectory_controller
interpolates too.
"""

import dataclasses
from typing import Any
from typing import List
from typing import Optional
from typing import Sequence
from typing import Tuple

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray
import scipy.interpolate
import scipy.linalg
import scipy.optimize
import yaml

from manip_dynamics.core.friction import Friction
from manip_dynamics.core.limits import effort_limits
from manip_dynamics.core.model import DynamicsModel
from manip_dynamics.core.values import FloatSequence
from manip_dynamics.identification.base import BaseParameters
from manip_dynamics.identification.errors import IdentificationError
from manip_dynamics.identification.fit import condition_of
from manip_dynamics.identification.regressor import Regressor

PERIOD = 10.0
HARMONICS = 5
#: Default velocity limit, as a fraction of the URDF's.
VELOCITY_FRACTION = 0.5
#: Default acceleration limit [rad/s^2 or m/s^2] (URDFs give none).
ACCELERATION = 3.0
#: Largest torque, as a fraction of the URDF's effort limit.
EFFORT_FRACTION = 0.8
#: Distance kept from the position limits, as a fraction of the range.
POSITION_MARGIN = 0.05
#: Samples per period for the condition number, and for the limits.
CONDITION_GRID = 100
LIMIT_GRID = 400
RANDOM_STARTS = 12


@dataclasses.dataclass(frozen=True)
class Limits:
    """What an excitation must stay within, per joint (arrays of n).

    Attributes:
        lower, upper: Positions reached at most [rad or m] (the margin applied).
        velocity: |qd| at most [rad/s or m/s].
        acceleration: |qdd| at most [rad/s^2 or m/s^2].
        effort: |tau| at most [N·m or N] (inf: none).
    """

    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    effort: NDArray[np.float64]


def _per_joint(value: Optional[Sequence[float]], default: NDArray[np.float64],
               what: str) -> NDArray[np.float64]:
    if value is None:
        return default
    array = np.asarray(value, dtype=float).reshape(-1)
    if array.size == 1:
        array = np.full(default.size, float(array[0]))
    if array.size != default.size or not np.all(array > 0.0):
        raise IdentificationError(f'{what}: expected one value > 0, or one per joint '
                                  f'({default.size}), got {list(array)}')
    return array


def limits_of(model: DynamicsModel, max_velocity: Optional[Sequence[float]] = None,
              max_acceleration: Optional[Sequence[float]] = None,
              effort_fraction: float = EFFORT_FRACTION,
              margin: float = POSITION_MARGIN) -> Limits:
    """Return the limits of a model's joints, with given velocity/acceleration limits.

    A joint without position limits (continuous) may turn +-pi from its start.
    """
    lower, upper = model.position_limits
    span = np.where(np.isfinite(upper - lower), upper - lower, 2.0 * np.pi)
    lower = np.where(np.isfinite(lower), lower + margin * span, -np.inf)
    upper = np.where(np.isfinite(upper), upper - margin * span, np.inf)
    pm = model.pinocchio_model
    urdf_velocity = np.array([pm.velocityLimit[pm.joints[pm.getJointId(j)].idx_v]
                              for j in model.joint_names])
    urdf_velocity = np.where(urdf_velocity > 0.0, urdf_velocity, 1.0)
    velocity = _per_joint(max_velocity, VELOCITY_FRACTION * urdf_velocity, '--max-velocity')
    acceleration = _per_joint(max_acceleration, np.full(model.n, ACCELERATION),
                              '--max-acceleration')
    return Limits(lower, upper, velocity, acceleration, effort_fraction * effort_limits(model))


def rest_basis(harmonics: int) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return (N_a, N_b): orthonormal bases of the a and b that start at rest (module doc)."""
    k = np.arange(1, harmonics + 1, dtype=float)
    N_a = scipy.linalg.null_space(np.vstack([np.ones_like(k), k ** 2]))
    N_b = scipy.linalg.null_space(k[None, :])
    return N_a, N_b


class FourierTrajectory:
    """q(t), qd(t), qdd(t) of the finite Fourier series of the module doc.

    Args:
        q0: Start (and end) pose [rad or m] (n,).
        a, b: Coefficients [rad/s] (n x K).
        period: Period of the base frequency [s].
        periods: Number of periods played.
    """

    def __init__(self, q0: ArrayLike, a: ArrayLike, b: ArrayLike, period: float,
                 periods: int = 1) -> None:
        self.q0 = np.asarray(q0, dtype=float)
        self.a = np.atleast_2d(np.asarray(a, dtype=float))
        self.b = np.atleast_2d(np.asarray(b, dtype=float))
        self.period = float(period)
        self.periods = int(periods)
        self.w = 2.0 * np.pi / self.period

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.q0.size

    @property
    def duration(self) -> float:
        """Time played [s]."""
        return self.period * self.periods

    def scaled(self, factors: ArrayLike) -> 'FourierTrajectory':
        """Return the trajectory with each joint's excursion times a factor."""
        f = np.asarray(factors, dtype=float).reshape(-1, 1)
        return FourierTrajectory(self.q0, self.a * f, self.b * f, self.period, self.periods)

    def sample(self, t: ArrayLike) \
            -> Tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Return (q, qd, qdd) at times t [s] (a number: arrays n; N times: N x n).

        Before 0 and after :attr:`duration` the arm is at rest at q0.
        """
        t = np.asarray(t, dtype=float)
        inside = (t >= 0.0) & (t <= self.duration)
        tt = np.where(inside, t, 0.0)[..., None, None]
        k = np.arange(1, self.a.shape[1] + 1)
        kw = k * self.w
        s, c = np.sin(kw * tt), np.cos(kw * tt)
        q = self.q0 + np.sum((self.a * s - self.b * (c - 1.0)) / kw, axis=-1)
        qd = np.sum(self.a * c + self.b * s, axis=-1)
        qdd = np.sum(kw * (self.b * c - self.a * s), axis=-1)
        still = ~inside[..., None]
        return (np.where(still, self.q0, q), np.where(still, 0.0, qd),
                np.where(still, 0.0, qdd))


def fit_limits(trajectory: FourierTrajectory, limits: Limits,
               grid: int = LIMIT_GRID) -> FourierTrajectory:
    """Scale each joint's excursion to just fit its position, velocity, acceleration limits.

    Checked on ``grid`` samples of one period; a joint whose excursion is zero stays.
    """
    t = np.linspace(0.0, trajectory.period, grid, endpoint=False)
    q, qd, qdd = trajectory.sample(t)
    d = q - trajectory.q0
    with np.errstate(divide='ignore', invalid='ignore'):
        up = np.where(d.max(axis=0) > 0.0, (limits.upper - trajectory.q0) / d.max(axis=0),
                      np.inf)
        down = np.where(d.min(axis=0) < 0.0, (limits.lower - trajectory.q0) / d.min(axis=0),
                        np.inf)
        velocity = limits.velocity / np.abs(qd).max(axis=0)
        acceleration = limits.acceleration / np.abs(qdd).max(axis=0)
    factors = np.nanmin(np.vstack([up, down, velocity, acceleration]), axis=0)
    factors = np.where(np.isfinite(factors), factors, 1.0)
    # Between two grid samples the excursion can exceed theirs by ~(pi K / grid)^2 / 2.
    return trajectory.scaled(np.maximum(factors, 0.0) * (1.0 - 4e-3))


def torques(model: DynamicsModel, friction: Friction, q: NDArray[np.float64],
            qd: NDArray[np.float64], qdd: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the model's joint torques along samples (N x n) [N·m]."""
    out = np.empty_like(q)
    for k in range(q.shape[0]):
        terms: Any = model.compute(q[k], qd[k], qdd[k], friction=friction)
        out[k] = terms.tau
    return out


def effort_ratio(model: DynamicsModel, friction: Friction, trajectory: FourierTrajectory,
                 limits: Limits, grid: int) -> float:
    """Return max |tau_i| / effort limit_i over ``grid`` samples of one period."""
    t = np.linspace(0.0, trajectory.period, grid, endpoint=False)
    tau = torques(model, friction, *trajectory.sample(t))
    with np.errstate(divide='ignore'):
        return float(np.max(np.abs(tau) / limits.effort))


def condition(regressor: Regressor, base: BaseParameters, trajectory: FourierTrajectory,
              grid: int = CONDITION_GRID) -> float:
    """Return the condition number of the column-scaled base regressor over one period."""
    t = np.linspace(0.0, trajectory.period, grid, endpoint=False)
    W = base.columns(regressor.stack(*trajectory.sample(t))).reshape(-1, base.size)
    return condition_of(W.T @ W)[0]


def check(model: DynamicsModel, friction: Friction, trajectory: FourierTrajectory,
          limits: Limits, grid: int = 2 * LIMIT_GRID) -> List[str]:
    """Return what the trajectory violates on a dense grid (empty: nothing).

    Positions are checked against the limits with the margin, velocities,
    accelerations and the model's torques against theirs (1e-9 relative slack).
    """
    t = np.linspace(0.0, trajectory.period, grid, endpoint=False)
    q, qd, qdd = trajectory.sample(t)
    tau = torques(model, friction, q, qd, qdd)
    names = model.joint_names
    found = []
    slack = 1.0 + 1e-9
    checks = (('position above the limit', q.max(axis=0) - limits.upper, 0.0),
              ('position below the limit', limits.lower - q.min(axis=0), 0.0),
              ('velocity', np.abs(qd).max(axis=0) - limits.velocity * slack, 0.0),
              ('acceleration', np.abs(qdd).max(axis=0) - limits.acceleration * slack, 0.0),
              ('torque', np.abs(tau).max(axis=0) - limits.effort * slack, 0.0))
    for what, excess, bound in checks:
        for i in np.flatnonzero(excess > bound + 1e-12):
            found.append(f'{names[i]}: {what} exceeded by {excess[i]:.3g}')
    return found


def _trajectory(x: NDArray[np.float64], q0: NDArray[np.float64],
                basis: Tuple[NDArray[np.float64], NDArray[np.float64]], period: float,
                periods: int) -> FourierTrajectory:
    N_a, N_b = basis
    n = q0.size
    xa = x[:n * N_a.shape[1]].reshape(n, N_a.shape[1])
    xb = x[n * N_a.shape[1]:].reshape(n, N_b.shape[1])
    return FourierTrajectory(q0, xa @ N_a.T, xb @ N_b.T, period, periods)


def _shrink_to_efforts(model: DynamicsModel, friction: Friction,
                       trajectory: FourierTrajectory, limits: Limits) -> FourierTrajectory:
    """Return the trajectory scaled uniformly so the torques stay within the limits."""
    if effort_ratio(model, friction, trajectory, limits, LIMIT_GRID) <= 1.0:
        return trajectory
    low, high = 0.0, 1.0
    for _ in range(20):
        middle = 0.5 * (low + high)
        candidate = trajectory.scaled(np.full(trajectory.n, middle))
        if effort_ratio(model, friction, candidate, limits, LIMIT_GRID) <= 1.0:
            low = middle
        else:
            high = middle
    if low == 0.0:
        raise IdentificationError('the arm cannot hold its start pose within the effort '
                                  'limits; choose another start pose (--pose)')
    return trajectory.scaled(np.full(trajectory.n, low))


@dataclasses.dataclass(frozen=True)
class Excitation:
    """An optimised excitation.

    Attributes:
        trajectory: The trajectory.
        condition: Its condition number (one period).
        evaluations: Condition numbers computed during the search.
    """

    trajectory: FourierTrajectory
    condition: float
    evaluations: int


def optimise(model: DynamicsModel, friction: Friction, regressor: Regressor,
             base: BaseParameters, q0: ArrayLike, limits: Limits, duration: float,
             period: float = PERIOD, harmonics: int = HARMONICS, iterations: int = 10,
             seed: int = 0) -> Excitation:
    """Return the excitation of least condition number found (module doc).

    Args:
        model: The nominal model (its torques are checked against the effort limits).
        friction: Its friction.
        regressor: The model's regressor.
        base: Its base parameters.
        q0: The start and end pose [rad or m].
        limits: The limits to stay within.
        duration: Time to fill [s]: a whole number of periods, at least one.
        period: Period of the base frequency [s].
        harmonics: K, the number of harmonics.
        iterations: L-BFGS-B iterations after the random starts.
        seed: Seed of the random starts.

    Raises:
        IdentificationError: q0 outside the limits, or no trajectory within them.
    """
    q0 = np.asarray(q0, dtype=float)
    if np.any(q0 < limits.lower) or np.any(q0 > limits.upper):
        bad = [model.joint_names[i] for i in
               np.flatnonzero((q0 < limits.lower) | (q0 > limits.upper))]
        raise IdentificationError(f'the start pose is outside the position limits (less '
                                  f'the {100 * POSITION_MARGIN:g} % margin) at {bad}')
    periods = max(1, int(round(duration / period)))
    basis = rest_basis(harmonics)
    n = q0.size
    size = n * (basis[0].shape[1] + basis[1].shape[1])
    rng = np.random.default_rng(seed)
    count = [0]

    t = np.linspace(0.0, period, CONDITION_GRID, endpoint=False)

    def cost(x: NDArray[np.float64]) -> float:
        candidate = fit_limits(_trajectory(x, q0, basis, period, periods), limits)
        count[0] += 1
        q, qd, qdd = candidate.sample(t)
        Y = regressor.stack(q, qd, qdd)
        W = base.columns(Y).reshape(-1, base.size)
        tau = regressor.torques(Y, regressor.nominal, qdd)
        with np.errstate(divide='ignore'):
            ratio = float(np.max(np.abs(tau) / limits.effort))
        return float(np.log(condition_of(W.T @ W)[0]) + 10.0 * max(0.0, ratio - 1.0) ** 2)

    starts = [rng.standard_normal(size) for _ in range(RANDOM_STARTS)]
    values = [cost(x) for x in starts]
    best = starts[int(np.argmin(values))]
    if iterations > 0:
        result = scipy.optimize.minimize(cost, best, method='L-BFGS-B',
                                         options={'maxiter': iterations, 'eps': 1e-4})
        if result.fun <= min(values):
            best = result.x
    trajectory = fit_limits(_trajectory(best, q0, basis, period, periods), limits)
    trajectory = _shrink_to_efforts(model, friction, trajectory, limits)
    problems = check(model, friction, trajectory, limits)
    if problems:
        raise IdentificationError('no excitation within the limits was found: '
                                  + '; '.join(problems[:3]))
    return Excitation(trajectory, condition(regressor, base, trajectory), count[0])


def _duration(seconds: float) -> str:
    ns = int(round(seconds * 1e9))
    return f'{{sec: {ns // 1_000_000_000}, nanosec: {ns % 1_000_000_000}}}'


def _numbers(values: FloatSequence, digits: int) -> str:
    return '[' + ', '.join(f'{float(v) + 0.0:.{digits}f}' for v in values) + ']'


def trajectory_yaml(joint_names: Sequence[str], trajectory: FourierTrajectory, rate: float,
                    comment: str = '') -> str:
    """Return the trajectory as a trajectory_msgs/JointTrajectory in YAML (module doc).

    Args:
        joint_names: The joints, in the trajectory's order.
        trajectory: The trajectory.
        rate: Points per second [Hz] (the last point is at the end, at rest).
        comment: Lines written first as YAML comments.
    """
    steps = max(1, int(round(trajectory.duration * rate)))
    t = np.linspace(0.0, trajectory.duration, steps + 1)
    q, qd, qdd = trajectory.sample(t)
    lines = [f'# {line}' if line else '#' for line in comment.splitlines()]
    lines += ['header:', '  stamp: {sec: 0, nanosec: 0}', "  frame_id: ''",
              'joint_names: [' + ', '.join(joint_names) + ']', 'points:']
    for k in range(t.size):
        lines.append(f'- {{positions: {_numbers(q[k], 7)}, velocities: {_numbers(qd[k], 6)}, '
                     f'accelerations: {_numbers(qdd[k], 5)}, '
                     f'time_from_start: {_duration(t[k])}}}')
    return '\n'.join(lines) + '\n'


class PlayedTrajectory:
    """A JointTrajectory file played back: quintic pieces through its points (module doc).

    Args:
        joint_names: The joints of the file.
        times: Each point's time_from_start [s] (increasing).
        positions, velocities, accelerations: Each point's values (N x n).

    Attributes:
        joint_names: The joints, in the order of every sample.
        duration: The last point's time [s]; after it the last point holds (at rest).
    """

    def __init__(self, joint_names: Sequence[str], times: NDArray[np.float64],
                 positions: NDArray[np.float64], velocities: NDArray[np.float64],
                 accelerations: NDArray[np.float64]) -> None:
        self.joint_names = tuple(joint_names)
        self.duration = float(times[-1] - times[0])
        values = np.stack([positions, velocities, accelerations], axis=1)
        self._q = scipy.interpolate.BPoly.from_derivatives(times - times[0], values)
        self._qd = self._q.derivative(1)
        self._qdd = self._q.derivative(2)

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    def sample(self, t: ArrayLike) \
            -> Tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Return (q, qd, qdd) at times t [s] (a number: arrays n; N times: N x n).

        Before the first point the arm rests at it, after the last at the last.
        """
        t = np.asarray(t, dtype=float)
        clipped = np.clip(t, 0.0, self.duration)
        q = self._q(clipped)
        moving = ((t > 0.0) & (t < self.duration))[..., None]
        return q, np.where(moving, self._qd(clipped), 0.0), np.where(moving,
                                                                     self._qdd(clipped), 0.0)


def read_trajectory(path: str, joints: Optional[Sequence[str]] = None) -> PlayedTrajectory:
    """Read a JointTrajectory YAML file (as :func:`trajectory_yaml` writes it).

    Points need positions; missing velocities or accelerations count as zeros. Times
    count from the first point.

    Args:
        path: The file.
        joints: The joints to play, in this order (default: the file's); the file may
            name others, which are dropped.

    Raises:
        IdentificationError: not such a file, points that do not fit the joints, or
            ``joints`` the file does not name.
    """
    try:
        with open(path, encoding='utf-8') as stream:
            # libyaml's loader when PyYAML has it: a long trajectory loads ten times faster.
            data = yaml.load(stream, Loader=getattr(yaml, 'CSafeLoader', yaml.SafeLoader))
    except (OSError, yaml.YAMLError) as err:
        raise IdentificationError(f'trajectory {path}: cannot be read ({err})') from None
    try:
        names = [str(name) for name in data['joint_names']]
        points = data['points']
        n = len(names)
        times, q, qd, qdd = [], [], [], []
        for point in points:
            stamp = point.get('time_from_start') or {}
            times.append(float(stamp.get('sec', 0)) + 1e-9 * float(stamp.get('nanosec', 0)))
            q.append([float(x) for x in point['positions']])
            qd.append([float(x) for x in point.get('velocities') or [0.0] * n])
            qdd.append([float(x) for x in point.get('accelerations') or [0.0] * n])
        arrays = [np.array(x, dtype=float) for x in (times, q, qd, qdd)]
    except (TypeError, KeyError, ValueError, AttributeError) as err:
        raise IdentificationError(f'trajectory {path}: not a trajectory_msgs/JointTrajectory '
                                  f'with joint_names and points ({err})') from None
    t = arrays[0]
    if t.size < 2 or np.any(np.diff(t) <= 0.0) or any(a.shape != (t.size, n)
                                                      for a in arrays[1:]):
        raise IdentificationError(f'trajectory {path}: needs at least two points with '
                                  f'increasing times and {n} values each')
    if joints is not None:
        missing = [j for j in joints if j not in names]
        if missing:
            raise IdentificationError(f'trajectory {path}: no values for joints {missing} '
                                      f'(it names {names})')
        columns = [names.index(j) for j in joints]
        arrays[1:] = [a[:, columns] for a in arrays[1:]]
        names = list(joints)
    return PlayedTrajectory(names, *arrays)
