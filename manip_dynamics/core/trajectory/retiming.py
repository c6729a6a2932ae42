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

"""Time-optimal retiming of a trajectory's path under effort and velocity limits.

The geometric path p(s) is the trajectory itself with s its time from start: between two
points, the quintic that matches both points' positions, velocities and accelerations
(what joint_trajectory_controller interpolates), so p'(s) and p''(s) are the planned
velocity and acceleration and path speed sd = ds/dt = 1 is the planned timing. A retiming
chooses sd(s) >= 0; along it

    tau = B p' sdd + (B p'' + C(p, p') p') sd^2 + g(p) + F_v p' sd + F_s sign(p' sd)

TOPP-RA (H. Pham, Q.-C. Pham, "A New Approach to Time-Optimal Path Parameterization
Based on Reachability Analysis", IEEE T-RO 34(3), 2018; the ``toppra`` package) finds the
fastest sd under constraints linear in (sdd, sd^2), with the interpolation discretization
(the constraints of each grid stage also hold at the next grid point; collocation chatters
where the path starts and ends at rest). The viscous term is linear in sd, not sd^2, and
the smoothed sign tanh(p' sd / eps) is neither; both are concave in sd^2, so each is
bounded by its tangent at a path speed (first the uniform stretch's, then each solution's)
on the side where friction adds to |tau| (:class:`_Torque`), and the problem solved again
(:data:`SOLVES` times at most): every solution respects the friction. URDF velocity
limits bound sd^2 <= (v_max / |p'|)^2, and ``no_faster_than_planned`` bounds sd <= 1.

The solution (sd^2 linear in s on each grid stage, constant sdd) is then sampled on the
path at every input point and every grid point, checked there, between them and on both
sides of each grid point against the exact efforts (:mod:`~manip_dynamics.core.trajectory.fit`)
and velocity limits; so is the quintic joint_trajectory_controller interpolates between
those points, which departs from the profile where sdd jumps; and the remaining overshoot
is closed by a uniform stretch of the retimed trajectory. The points handed out lie on
p(s) and are exactly the ones checked.
"""

import dataclasses
import logging
import math
from typing import Callable
from typing import List
from typing import Optional
from typing import Tuple

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray
from scipy.interpolate import PPoly
import toppra
from toppra.constraint import DiscretizationType
from toppra.constraint.linear_constraint import canlinear_colloc_to_interpolate
from toppra.constraint.linear_constraint import LinearConstraint
from toppra.interpolator import AbstractGeometricPath
# toppra imports its solver when a problem is first built: here instead, with the rest of
# toppra, so that it is not imported in the middle of a retiming.
from toppra.solverwrapper import cy_seidel_solverwrapper  # noqa: F401

from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.trajectory import fit
from manip_dynamics.core.trajectory.efforts import EffortSplit
from manip_dynamics.core.trajectory.efforts import PathDynamics
from manip_dynamics.core.trajectory.points import Trajectory

#: Times the TOPP-RA problem is solved with friction from the previous solution.
SOLVES = 4
#: A checked result stretched by more than this is solved again on a grid refined where
#: the profile's samples exceeded their limits by more than this share (at most
#: REFINEMENTS times, REFINE_POINTS points added each).
REFINE_ABOVE = 1.02
REFINEMENTS = 2
REFINE_POINTS = 200
#: The residual stretch is searched in steps of this share, this many (then time_scale).
STRETCH_STEP = 1e-3
STRETCH_STEPS = 60
#: Instants checked inside each segment of the executed quintic between output points,
#: and the relative margin their efforts and speeds keep, for its maximum between them.
BETWEEN = 16
BETWEEN_MARGIN = 1e-3
#: Instants checked inside a segment that lies within one grid stage.
BETWEEN_SPARSE = 4
#: The solves stop early once sd changes by less than this share between two.
SOLVE_TOLERANCE = 1e-3
#: Fewest and most grid points of the TOPP-RA discretization.
GRID_MIN = 100
GRID_MAX = 300
#: Bound on sd^2 where nothing else bounds it, s running over [0, 1]: toppra caps its
#: feasible sets there too (constants.MAXX), and its LPs fail with much larger bounds. It
#: allows a retimed duration down to 1/100 s.
FREE_X = 1e4
#: |qd| below this [rad/s or m/s] at the first (last) point: it starts (ends) at rest.
AT_REST = 1e-9

# toppra logs every numerical retry as a warning; the result is checked here anyway.
logging.getLogger('toppra').setLevel(logging.ERROR)

#: What a toppra constraint computes on a grid: (a, b, c, F, g, ubound, xbound), None for
#: a part that does not apply.
ConstraintParams = Tuple[Optional[NDArray[np.float64]], ...]
#: (p', B p', B p'' + C p', g) on a grid, shape (grid points, n) each.
GridTerms = Tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
                  NDArray[np.float64]]


class RetimingError(DynamicsError):
    """No time-optimal retiming fits the limits (or the solver failed)."""


class HermitePath(AbstractGeometricPath):
    """A trajectory's path p(s), s its time from start: piecewise quintic Hermite.

    Args:
        trajectory: At least two points.
    """

    def __init__(self, trajectory: Trajectory) -> None:
        t, q, v, a = trajectory.t, trajectory.q, trajectory.qd, trajectory.qdd
        h = np.diff(t)[:, None]
        dq = np.diff(q, axis=0)
        v0, v1, a0, a1 = v[:-1], v[1:], a[:-1], a[1:]
        coefficients = np.stack([
            (12.0 * dq - 6.0 * (v1 + v0) * h + (a1 - a0) * h * h) / (2.0 * h ** 5),
            (-30.0 * dq + (14.0 * v1 + 16.0 * v0) * h + (3.0 * a0 - 2.0 * a1) * h * h)
            / (2.0 * h ** 4),
            (20.0 * dq - (8.0 * v1 + 12.0 * v0) * h - (3.0 * a0 - a1) * h * h) / (2.0 * h ** 3),
            0.5 * a0, v0, q[:-1]])
        self._p = PPoly(coefficients, t)
        self._dp = self._p.derivative()
        self._ddp = self._dp.derivative()
        self._dof = q.shape[1]
        self._interval = np.array([t[0], t[-1]])

    def __call__(self, path_positions: ArrayLike, order: int = 0) -> NDArray[np.float64]:
        """Return p, p' or p'' (order 0, 1, 2) at path positions s."""
        return (self._p, self._dp, self._ddp)[order](path_positions)

    @property
    def dof(self) -> int:
        """Number of joints."""
        return self._dof

    @property
    def path_interval(self) -> NDArray[np.float64]:
        """First and last s [s]."""
        return self._interval


class _Torque(LinearConstraint):
    """|tau_j| <= L_j for the limited joints, friction bounded around a path speed sd0(s).

    Along the path, joint j's friction is sign(p'_j) h_j(x), x = sd^2, with
    h_j(x) = F_v |p'_j| sqrt(x) + F_s tanh(|p'_j| sqrt(x) / eps): increasing and concave in x,
    so below its tangent at any x0 > 0. The bound on the side friction pushes towards takes
    the tangent at x0 = sd0^2; the other side takes h >= 0 (friction's help is not counted).
    Both are linear in x, and every solution respects the true friction (up to the grid).
    With the exact sign, F_s sign(p') is exact for x > 0 and enters both sides as is.
    """

    def __init__(self, dynamics: PathDynamics, sd: NDArray[np.float64]) -> None:
        super().__init__()
        self.dynamics = dynamics
        self.sd = sd
        self.dof = dynamics.n
        self.identical = True
        self.set_discretization_type(DiscretizationType.Interpolation)
        #: The last grid and :meth:`terms` on it.
        self._cache: Optional[Tuple[NDArray[np.float64], GridTerms]] = None

    def terms(self, path: HermitePath, gridpoints: NDArray[np.float64]) -> GridTerms:
        """Return (p', B p', B p'' + C p', g) on the grid (computed once per grid)."""
        if self._cache is None or self._cache[0] is not gridpoints:
            p, ps, pss = path(gridpoints, 0), path(gridpoints, 1), path(gridpoints, 2)
            zeros = np.zeros_like(ps)
            dyn = self.dynamics
            self._cache = (gridpoints, (ps, dyn.evaluate(p, zeros, ps, False),
                                        dyn.evaluate(p, ps, pss, False),
                                        dyn.evaluate(p, zeros, zeros, True)))
        return self._cache[1]

    def friction_bound(self, ps: NDArray[np.float64]) \
            -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return (alpha, beta): h(x) <= alpha + beta x, the tangent at x0 = sd0^2."""
        friction = self.dynamics.friction
        speed = np.abs(ps)
        root = np.maximum(self.sd, 1e-6 * max(float(np.max(self.sd)), 1e-12))[:, None]
        viscous = friction.viscous * speed
        alpha = 0.5 * viscous * root
        beta = 0.5 * viscous / root
        eps = friction.sign_epsilon
        if eps > 0.0:
            A = speed / eps
            h0 = friction.coulomb * np.tanh(A * root)
            sech = 1.0 / np.cosh(np.minimum(A * root, 350.0))
            slope = friction.coulomb * A * sech * sech / (2.0 * root)
            alpha = alpha + h0 - slope * root * root
            beta = beta + slope
        return alpha, beta

    def compute_constraint_params(self, path: HermitePath,
                                  gridpoints: NDArray[np.float64]) -> ConstraintParams:
        ps, a, b, c = self.terms(path, gridpoints)
        friction = self.dynamics.friction
        sign = np.sign(ps)
        if friction.sign_epsilon == 0.0:
            c = c + friction.coulomb * sign
        alpha, beta = self.friction_bound(ps)
        pushing_up, pushing_down = sign > 0.0, sign < 0.0
        limits = self.dynamics.effort_limits
        limited = np.flatnonzero(np.isfinite(limits))
        # w = [tau as the upper bounds see it, tau as the lower bounds see it].
        b_w = np.concatenate([b + np.where(pushing_up, beta, 0.0),
                              b - np.where(pushing_down, beta, 0.0)], axis=1)
        c_w = np.concatenate([c + np.where(pushing_up, alpha, 0.0),
                              c - np.where(pushing_down, alpha, 0.0)], axis=1)
        a_w = np.concatenate([a, a], axis=1)
        n = self.dof
        F = np.zeros((2 * limited.size, 2 * n))
        F[np.arange(limited.size), limited] = 1.0
        F[limited.size + np.arange(limited.size), n + limited] = -1.0
        g = np.concatenate([limits[limited], limits[limited]])
        return canlinear_colloc_to_interpolate(a_w, b_w, c_w, F, g, None, None, gridpoints,
                                               identical=True)


class _PathSpeed(LinearConstraint):
    """sd^2 <= (v_max / |p'|)^2 per joint, and sd <= the planned speed if given."""

    def __init__(self, velocity_limits: NDArray[np.float64], planned: Optional[float],
                 dof: int) -> None:
        super().__init__()
        self.velocity_limits = velocity_limits
        self.planned = planned
        self.dof = dof

    def compute_constraint_params(self, path: HermitePath,
                                  gridpoints: NDArray[np.float64]) -> ConstraintParams:
        ps = np.abs(path(gridpoints, 1))
        limits = self.velocity_limits
        x_max = np.full(gridpoints.size, FREE_X if self.planned is None else self.planned ** 2)
        limited = np.isfinite(limits)
        if limited.any():
            with np.errstate(divide='ignore'):
                ratio = np.where(ps[:, limited] > 0.0, limits[limited] / ps[:, limited], np.inf)
            x_max = np.minimum(x_max, np.min(ratio, axis=1) ** 2)
        xbound = np.stack([np.zeros(gridpoints.size), np.minimum(x_max, FREE_X)], axis=1)
        return None, None, None, None, None, None, xbound


def grid(t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the TOPP-RA grid on s: the input times, subdivided or thinned.

    Between :data:`GRID_MIN` and :data:`GRID_MAX` points: each segment split evenly when
    there are too few, every k-th input time (first and last kept) when too many.
    """
    count = t.size
    if count > GRID_MAX:
        index = np.unique(np.round(np.linspace(0, count - 1, GRID_MAX)).astype(int))
        return t[index]
    if count - 1 >= GRID_MIN:
        return t.copy()
    parts = math.ceil(GRID_MIN / (count - 1))
    fine = t[:-1, None] + np.diff(t)[:, None] * (np.arange(parts) / parts)[None, :]
    return np.append(fine.reshape(-1), t[-1])


@dataclasses.dataclass(frozen=True)
class Retimed:
    """A time-optimal retiming that has been checked.

    Attributes:
        trajectory: The retimed points (on the input's path), stretch included.
        efforts: Their efforts, within the effort limits [N·m or N], shape (M, n).
        duration: Time from its first point to its last [s].
        stretch: The uniform stretch that closed the overshoot left by the
            discretization and the friction estimate (1: none); for ``method``
            'uniform', the whole stretch.
        solves: TOPP-RA solves run.
        method: 'topp-ra', or 'uniform' when the uniform stretch (velocity limits
            included) was faster than the checked TOPP-RA result.
    """

    trajectory: Trajectory
    efforts: NDArray[np.float64]
    duration: float
    stretch: float
    solves: int
    method: str


class _Profile:
    """sd(s) from TOPP-RA: sd^2 linear in s on each grid stage."""

    def __init__(self, gridpoints: NDArray[np.float64], sd: NDArray[np.float64]) -> None:
        self.s = gridpoints
        self.x = sd * sd
        self.sd = sd
        self.u = np.diff(self.x) / (2.0 * np.diff(gridpoints))
        step = np.diff(gridpoints)
        total = sd[:-1] + sd[1:]
        with np.errstate(divide='ignore'):
            dt = np.where(total > 0.0, 2.0 * step / total, np.inf)
        self.t = np.concatenate([[0.0], np.cumsum(dt)])

    def sample(self, s: NDArray[np.float64], stage: NDArray[np.intp]) \
            -> Tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Return (t - t_0, sd, sdd) at s on the given stages."""
        ds = s - self.s[stage]
        x = np.maximum(self.x[stage] + 2.0 * self.u[stage] * ds, 0.0)
        sd = np.sqrt(x)
        total = self.sd[stage] + sd
        with np.errstate(divide='ignore', invalid='ignore'):
            dt = np.where(total > 0.0, 2.0 * ds / total, 0.0)
        return self.t[stage] + dt, sd, self.u[stage]


def _end_speeds(trajectory: Trajectory, no_faster_than_planned: bool,
                planned: float) -> List[Tuple[float, float]]:
    """Return the (sd_start, sd_end) pairs to try, best first.

    An end that moves keeps its planned speed. An end at rest is at rest for any sd
    (qd = p' sd = 0): the planned speed there keeps the planned timing near it when the
    retiming may not be faster than planned, else sd = 0 (the classical rest-to-rest
    bounds); a retiming that cannot leave (or reach) a rest end at the planned speed
    starts (ends) from sd = 0 instead.
    """
    def speeds(row: NDArray[np.float64]) -> Tuple[float, bool]:
        at_rest = bool((np.abs(row) < AT_REST).all())
        return (planned if no_faster_than_planned or not at_rest else 0.0), at_rest

    start, start_rest = speeds(trajectory.qd[0])
    end, end_rest = speeds(trajectory.qd[-1])
    pairs = [(start, end)]
    fallback = (0.0 if start_rest else start, 0.0 if end_rest else end)
    if fallback != pairs[0]:
        pairs.append(fallback)
    return pairs


def time_optimal(dynamics: PathDynamics, trajectory: Trajectory,
                 no_faster_than_planned: bool = True, velocity_limits: bool = True,
                 between_chunks: Optional[Callable[[], None]] = None,
                 split: Optional[EffortSplit] = None) -> Retimed:
    """Retime a trajectory's path as fast as the effort (and velocity) limits allow.

    The friction is first taken at the uniform stretch's speed (sd = planned / time_scale),
    then at each solution's. The result is never slower than the uniform stretch that also
    fits the velocity limits: when the checked TOPP-RA result is (a friction estimate far
    off), that stretch is handed out instead (``method`` 'uniform').

    Args:
        dynamics: The model's batched dynamics, limits and friction.
        trajectory: The trajectory (at least two points), in ``dynamics``' joint order.
        no_faster_than_planned: Never run a part of the path faster than planned.
        velocity_limits: Respect the URDF velocity limits too.
        between_chunks: Called between batches of dynamics evaluations.
        split: ``dynamics.split(trajectory)`` if already computed.

    Returns:
        The retimed trajectory: positions on the input's path, every point within the
        effort (and velocity) limits, checked.

    Raises:
        RetimingError: fewer than two points, or no retiming fits the limits.
    """
    if trajectory.points < 2:
        raise RetimingError('a time-optimal retiming needs at least two points')
    split = split if split is not None else dynamics.split(trajectory, between_chunks)
    vmax = dynamics.velocity_limits if velocity_limits else np.full(dynamics.n, np.inf)
    k = fit.time_scale(split, dynamics.effort_limits).k
    uniform = _uniform(dynamics, trajectory, split, k, vmax) if math.isfinite(k) else None
    # The path runs over s in [0, 1] (s = (t - t_0) / duration): the planned path speed is
    # 1 / duration, and the solver's numbers are of the same size whatever the duration.
    duration = trajectory.duration
    normal = Trajectory(trajectory.joints, (trajectory.t - trajectory.t[0]) / duration,
                        trajectory.q, trajectory.qd * duration,
                        trajectory.qdd * duration * duration)
    planned = 1.0 / duration
    path = HermitePath(normal)
    gridpoints = grid(normal.t)
    speed = _PathSpeed(vmax, planned if no_faster_than_planned else None, dynamics.n)
    ends = _end_speeds(trajectory, no_faster_than_planned, planned)
    sd = np.full(gridpoints.size, planned / k if math.isfinite(k) else planned)
    solves = 0
    result: Optional[Retimed] = None
    for refinement in range(REFINEMENTS + 1):
        found, more = _solve(dynamics, path, gridpoints, sd, speed, ends, between_chunks)
        solves += more
        if found is None:
            break
        # Two ways of handing out qdd at the grid points; the faster that checks.
        candidates = []
        refused: Optional[RetimingError] = None
        for mean_at_grid in (False, True):
            try:
                candidates.append(_checked(dynamics, normal, trajectory.t[0], path,
                                           _Profile(gridpoints, found), vmax, solves,
                                           between_chunks, mean_at_grid))
            except RetimingError as err:
                refused = err
            if candidates and candidates[0][0].stretch <= 1.0 + BETWEEN_MARGIN:
                break  # the quintic follows the profile: nothing to gain
        if not candidates:
            if uniform is None and result is None and refused is not None:
                raise refused
            break
        checked, over = min(candidates, key=lambda c: c[0].duration)
        if result is None or checked.duration < result.duration:
            result = checked
        if checked.stretch <= REFINE_ABOVE or over.size == 0 or refinement == REFINEMENTS:
            break
        # The overshoot comes from between grid points (a pose where gravity nearly fills
        # a limit, a torque peak): put grid points there and solve again.
        finer = np.union1d(gridpoints, over[:REFINE_POINTS])
        sd = np.interp(finer, gridpoints, found)
        gridpoints = finer
    if uniform is not None and (result is None or uniform.duration < result.duration):
        return dataclasses.replace(uniform, solves=solves)
    if result is None:
        raise RetimingError('no time-optimal retiming of this path fits the effort and '
                            'velocity limits (TOPP-RA found the path uncontrollable)')
    return result


def _solve(dynamics: PathDynamics, path: HermitePath, gridpoints: NDArray[np.float64],
           sd: NDArray[np.float64], speed: _PathSpeed, ends: List[Tuple[float, float]],
           between_chunks: Optional[Callable[[], None]]) \
        -> Tuple[Optional[NDArray[np.float64]], int]:
    """Solve TOPP-RA up to SOLVES times, friction bounded around each last solution.

    Returns:
        (sd on the grid, or None when no solve succeeded; solves run).
    """
    torque = _Torque(dynamics, sd)
    found: Optional[NDArray[np.float64]] = None
    solves = 0
    for _ in range(SOLVES):
        torque.sd = sd
        new: Optional[NDArray[np.float64]] = None
        for start, end in ends:
            solver = toppra.algorithm.TOPPRA([torque, speed], path, gridpoints=gridpoints,
                                             solver_wrapper='seidel')
            new = solver.compute_parameterization(start, end)[1]
            solves += 1
            if new is not None and np.isfinite(new).all():
                break
            new = None
        if between_chunks is not None:
            between_chunks()
        if new is None:
            break
        converged = found is not None and \
            np.max(np.abs(new - sd)) <= SOLVE_TOLERANCE * max(float(np.max(sd)), 1e-12)
        sd = found = new
        if converged:
            break
    return found, solves


def _uniform(dynamics: PathDynamics, trajectory: Trajectory, split: EffortSplit, k: float,
             vmax: NDArray[np.float64]) -> Optional[Retimed]:
    """Return the uniform stretch that fits the effort and velocity limits (t_0 kept)."""
    limited = np.isfinite(vmax)
    k_v = float(np.max(np.abs(trajectory.qd[:, limited]) / vmax[limited])) \
        if limited.any() else 0.0
    stretch = max(k, k_v * (1.0 + fit.MARGIN) if k_v > 1.0 else 1.0)
    try:
        stretch, efforts = fit.fitted_efforts(split, dynamics.effort_limits, stretch)
    except ValueError:
        return None
    t0 = trajectory.t[0]
    points = Trajectory(trajectory.joints, t0 + stretch * (trajectory.t - t0), trajectory.q,
                        trajectory.qd / stretch, trajectory.qdd / (stretch * stretch))
    return Retimed(points, efforts, points.duration, stretch, 0, 'uniform')


def _checked(dynamics: PathDynamics, normal: Trajectory, t0: float, path: HermitePath,
             profile: _Profile, vmax: NDArray[np.float64], solves: int,
             between_chunks: Optional[Callable[[], None]], mean_at_grid: bool = False) \
        -> Tuple[Retimed, NDArray[np.float64]]:
    """Sample the profile densely, stretch it until every sample fits.

    ``normal`` is the input on s in [0, 1]; the points start at the input's first time t0.
    At an inner grid point the output's qdd is the next stage's, or with ``mean_at_grid``
    the mean of both stages'.

    Returns:
        (the :class:`Retimed` points, the s of the samples over a limit before the stretch,
        worst first).
    """
    gridpoints = profile.s
    last = gridpoints.size - 2
    s_out = np.union1d(normal.t, gridpoints)
    out_stage = np.clip(np.searchsorted(gridpoints, s_out, side='right') - 1, 0, last)
    middle = 0.5 * (s_out[:-1] + s_out[1:])
    mid_stage = np.clip(np.searchsorted(gridpoints, middle, side='right') - 1, 0, last)
    # Each inner grid point once more with the stage that ends there (sdd jumps there).
    inner = gridpoints[1:-1]
    left_stage = np.arange(inner.size)
    s_all = np.concatenate([s_out, middle, inner])
    stage = np.concatenate([out_stage, mid_stage, left_stage])
    t, sd, sdd = profile.sample(s_all, stage)
    if not np.isfinite(t).all():
        raise RetimingError('the time-optimal profile stops on the path (sd = 0 between two '
                            'grid points): no retiming fits the limits')
    p, ps, pss = path(s_all, 0), path(s_all, 1), path(s_all, 2)
    qd = ps * sd[:, None]
    qdd = ps * sdd[:, None] + pss * (sd * sd)[:, None]
    # What joint_trajectory_controller executes between two output points: the quintic
    # through both points' q, qd and qdd, which leaves the profile where sdd jumps (at a
    # grid point the output carries the next stage's qdd). Checked too, at BETWEEN
    # instants of each segment; a uniform stretch of the points stretches it alike.
    count = s_out.size
    if mean_at_grid:
        # The output's qdd at an inner grid point: the mean of both stages' (tau is affine
        # in sdd there, so it fits where both do), which the quintic may follow better.
        at_grid = np.flatnonzero(np.isin(s_out, inner))
        left = count + middle.size + np.searchsorted(inner, s_out[at_grid])
        qdd[at_grid] = 0.5 * (qdd[at_grid] + qdd[left])
    executed = HermitePath(Trajectory(dynamics.joints, t[:count], p[:count], qd[:count],
                                      qdd[:count]))
    # Densely where a segment ends at an inner grid point (sdd jumps there), sparsely in
    # the others, which lie inside one stage.
    jumps = np.zeros(count - 1, dtype=bool)
    at_inner = np.flatnonzero(np.isin(s_out, inner))
    jumps[at_inner[at_inner < count - 1]] = True
    jumps[at_inner[at_inner > 0] - 1] = True
    t_parts, s_parts = [], []
    for where, instants in ((jumps, BETWEEN), (~jumps, BETWEEN_SPARSE)):
        fractions = np.arange(1, instants + 1) / (instants + 1)
        index = np.flatnonzero(where)
        t_parts.append((t[index, None] + (t[index + 1] - t[index])[:, None] * fractions)
                       .ravel())
        s_parts.append((s_out[index, None] + (s_out[index + 1] - s_out[index])[:, None]
                        * fractions).ravel())
    t_between, s_between = np.concatenate(t_parts), np.concatenate(s_parts)
    s_all = np.concatenate([s_all, s_between])
    t = np.concatenate([t, t_between])
    p = np.concatenate([p, executed(t_between, 0)])
    qd = np.concatenate([qd, executed(t_between, 1)])
    qdd = np.concatenate([qdd, executed(t_between, 2)])
    dense = Trajectory(dynamics.joints, t, p, qd, qdd)
    split = dynamics.split(dense, between_chunks)
    limits = dynamics.effort_limits
    # The quintic's samples stand for its maximum between them: checked with a margin.
    profiled = s_all.size - s_between.size
    shares = np.ones(s_all.size)
    shares[profiled:] = 1.0 + BETWEEN_MARGIN
    limited = np.isfinite(vmax)
    speeds = np.abs(qd[:, limited]) / vmax[limited] if limited.any() else np.zeros((t.size, 1))
    speeds = speeds * shares[:, None]
    k_v = float(np.max(speeds))
    ratios = fit.limit_ratios(split.efforts(), limits) * shares[:, None]
    # Where the profile itself exceeds by more than REFINE_ABOVE, grid points may help
    # (time_optimal refines there); the quintic's overshoot at sdd jumps they do not cure.
    worst = np.maximum(np.max(ratios, axis=1), np.max(speeds, axis=1))[:profiled]
    over = s_all[:profiled][np.argsort(-worst)[:int(np.count_nonzero(worst > REFINE_ABOVE))]]
    start = k_v * (1.0 + fit.MARGIN) if k_v > 1.0 else 1.0
    stretch = _residual_stretch(dynamics, split, shares, profiled, start)
    efforts = split.efforts(stretch)
    points = Trajectory(dynamics.joints, t0 + stretch * t[:count], p[:count],
                        qd[:count] / stretch, qdd[:count] / (stretch * stretch))
    if limited.any() and (np.abs(points.qd[:, limited]) > vmax[limited]).any():
        raise RetimingError('the retimed trajectory does not check within the velocity '
                            'limits')
    return Retimed(points, efforts[:count], points.duration, stretch, solves, 'topp-ra'), over


def _residual_stretch(dynamics: PathDynamics, split: EffortSplit, shares: NDArray[np.float64],
                      profiled: int, start: float) -> float:
    """Return the smallest stretch >= start at which every sample of ``split`` fits.

    Searched in steps of STRETCH_STEP (ten at a time, then one by one); failing that, the
    time scale, from which on every stretch fits. Sample i's efforts count ``shares[i]``
    times (the quintic's samples, from ``profiled`` on, with their margin).
    """
    limits = dynamics.effort_limits

    def fits(k: float) -> bool:
        return bool((fit.limit_ratios(split.efforts(k), limits) * shares[:, None] <= 1.0).all())

    # Steps of STRETCH_STEP, taken ten at a time, then one by one in the first ten that fit.
    if fits(start):
        return start
    for coarse in range(10, STRETCH_STEPS + 1, 10):
        if fits(start * (1.0 + STRETCH_STEP) ** coarse):
            for step in range(coarse - 9, coarse + 1):
                k = start * (1.0 + STRETCH_STEP) ** step
                if fits(k):
                    return k
    # The profile's samples against the limits, the quintic's against limits less the margin.
    parts = [(_rows(split, slice(0, profiled)), limits),
             (_rows(split, slice(profiled, None)), limits / (1.0 + BETWEEN_MARGIN))]
    stretch = start
    for part, bound in parts:
        scale = fit.time_scale(part, bound)
        if math.isinf(scale.k):
            raise RetimingError('no retiming of this path fits: gravity, Coulomb friction and '
                                f'payload alone exceed the limit of '
                                f'{dynamics.joints[scale.joint]} on it')
        stretch = max(stretch, scale.k)
    try:
        for part, bound in parts + parts[:1]:  # the first again if the second raised k
            stretch = fit.fitted_efforts(part, bound, stretch)[0]
    except ValueError as err:
        raise RetimingError(f'the retimed trajectory does not check within the limits: '
                            f'{err}') from None
    return stretch


def _rows(split: EffortSplit, rows: slice) -> EffortSplit:
    """Return the split of some samples only."""
    return dataclasses.replace(split, gravity=split.gravity[rows],
                               inertial=split.inertial[rows], qd=split.qd[rows])
