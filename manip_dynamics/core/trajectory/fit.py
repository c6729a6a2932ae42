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

"""Whether a trajectory's efforts fit the effort limits, and the uniform stretch that fits.

With u = 1/k, the effort of joint j at point i of the trajectory stretched by k is

    f(u) = g + F_s sign(qd) + F_v qd u + (B qdd + C qd) u^2              (exact sign)
    f(u) = g + F_s tanh(qd u / eps) + F_v qd u + (B qdd + C qd) u^2      (eps > 0)

(:mod:`~manip_dynamics.core.trajectory.efforts`). The time scale is the smallest k >= 1
such that every k' >= k is within the limits: with u_exit the infimum of the u > 0 where
some |f(u)| exceeds its limit L, k = max(1, 1/u_exit); k = 1 when no |f| exceeds its limit
for u in (0, 1], +inf when u_exit = 0 (the static part, reached as k grows, exceeds a
limit). This is not "the smallest k that is within": slowing down can leave the limits
again when viscous friction and B qdd + C qd pull opposite ways, and k is what a user
may slow down from safely.

For the exact sign f is a quadratic in u and u_exit has a closed form. For tanh, each
(point, joint) whose envelope (the quadratic with the tanh term at 0 and at its u = 1
value) leaves the limits on (0, 1] is solved exactly: f'' is 2 (d - K a^2 phi(a u)) with
phi(x) = tanh(x) sech^2(x) unimodal, so f'' has at most two zeros (a cubic in tanh), f' at
most one zero between them (bisection), and on each of the resulting monotone pieces the
first crossing of a limit is found by bisection. Only the bracket's lower end is used, and
the reported k carries a relative margin of :data:`MARGIN` (well inside 0.1 %), so it is
never below the exact value; the efforts at k are recomputed and checked before a
stretched trajectory is handed out.
"""

import dataclasses
import math
from typing import List
from typing import Optional
from typing import Tuple
from typing import Union

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray

from manip_dynamics.core.trajectory.efforts import EffortSplit
from manip_dynamics.core.trajectory.points import Trajectory

#: Levels, as diagnostic_msgs/DiagnosticStatus numbers them.
OK = 0
WARN = 1
ERROR = 2
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR'}

#: Relative margin added to the exact time scale (and to the residual stretch of a
#: retimed trajectory), so that round-off cannot leave an effort over its limit.
MARGIN = 1e-6
#: Bisection steps on [0, 1]: the bracket is then below 1e-12 wide, far inside MARGIN.
BISECTION_STEPS = 40


@dataclasses.dataclass(frozen=True)
class TimeScale:
    """The smallest safe uniform stretch and where it is decided.

    Attributes:
        k: The time scale (1: already safe; +inf: no stretch fits).
        point: The point that decides it (-1 when k is 1).
        joint: The joint column that decides it (-1 when k is 1).
    """

    k: float
    point: int = -1
    joint: int = -1


def first_exceed(c0: ArrayLike, c1: ArrayLike, c2: ArrayLike) -> NDArray[np.float64]:
    """Return inf{u > 0 : c0 + c1 u + c2 u^2 > 0} per entry (+inf: never).

    A root where the quadratic only touches 0 (a double root) is no exceedance.
    """
    c0, c1, c2 = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (c0, c1, c2)))
    out = np.full(c0.shape, np.inf)
    with np.errstate(divide='ignore', invalid='ignore'):
        out[c0 > 0.0] = 0.0
        zero = c0 == 0.0
        out[zero & ((c1 > 0.0) | ((c1 == 0.0) & (c2 > 0.0)))] = 0.0
        later = zero & (c1 < 0.0) & (c2 > 0.0)
        out[later] = -c1[later] / c2[later]
        inside = c0 < 0.0
        line = inside & (c2 == 0.0) & (c1 > 0.0)
        out[line] = -c0[line] / c1[line]
        disc = c1 * c1 - 4.0 * c2 * c0
        root = np.sqrt(np.maximum(disc, 0.0))
        q = -0.5 * (c1 + np.where(c1 >= 0.0, root, -root))
        r_a = q / c2
        r_b = c0 / q
        convex = inside & (c2 > 0.0)
        out[convex] = np.maximum(r_a, r_b)[convex]
        hump = inside & (c2 < 0.0) & (disc > 0.0) & (c1 > 0.0)
        out[hump] = np.minimum(r_a, r_b)[hump]
    return out


def _quadratic_exit(s: NDArray[np.float64], v: NDArray[np.float64], d: NDArray[np.float64],
                    limit: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return u_exit of |s + v u + d u^2| <= limit per entry."""
    return np.minimum(first_exceed(s - limit, v, d), first_exceed(-s - limit, -v, -d))


class _Smooth:
    """f(u) = c + K tanh(A u) + v u + d u^2 for entries with K != 0 and A > 0."""

    def __init__(self, c: NDArray[np.float64], K: NDArray[np.float64], A: NDArray[np.float64],
                 v: NDArray[np.float64], d: NDArray[np.float64],
                 limit: NDArray[np.float64]) -> None:
        self.c, self.K, self.A, self.v, self.d, self.limit = c, K, A, v, d, limit

    def f(self, u: NDArray[np.float64],
          rows: Union[slice, NDArray[np.intp]] = slice(None)) -> NDArray[np.float64]:
        """Return the value at u of the entries ``rows`` (u: one value per row)."""
        return (self.c[rows] + self.K[rows] * np.tanh(self.A[rows] * u)
                + (self.v[rows] + self.d[rows] * u) * u)

    def df(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return f'(u); u is (m,) or (m, k)."""
        K, A, v, d = self.K, self.A, self.v, self.d
        if u.ndim == 2:
            K, A, v, d = K[:, None], A[:, None], v[:, None], d[:, None]
        sech = 1.0 / np.cosh(np.minimum(A * u, 350.0))
        return K * A * sech * sech + v + 2.0 * d * u

    def inflections(self) -> NDArray[np.float64]:
        """Return the zeros of f'' in (0, 1) as an (m, 2) array (1.0 where none)."""
        K, A, d = self.K, self.A, self.d
        with np.errstate(divide='ignore', invalid='ignore'):
            r = d / (K * A * A)
        out = np.ones((r.size, 2))
        valid = (r > 0.0) & (r < 2.0 / (3.0 * math.sqrt(3.0)))
        if valid.any():
            theta = np.arccos(np.clip(-1.5 * math.sqrt(3.0) * r[valid], -1.0, 1.0))
            roots = np.stack([2.0 / math.sqrt(3.0) * np.cos(theta / 3.0 - 2.0 * math.pi * j / 3.0)
                              for j in range(3)], axis=1)
            roots = np.where((roots > 0.0) & (roots < 1.0), roots, np.nan)
            roots = np.sort(roots, axis=1)[:, :2]  # NaN sort last; two positive roots
            with np.errstate(invalid='ignore'):
                u = np.arctanh(roots) / A[valid, None]
            u = np.where(np.isfinite(u) & (u > 0.0) & (u < 1.0), u, 1.0)
            out[valid] = u
        return out

    def exits(self) -> NDArray[np.float64]:
        """Return u_exit in [0, 1] per entry (+inf: no exceedance for u in (0, 1])."""
        m = self.c.size
        bounds = np.concatenate([np.zeros((m, 1)), self.inflections(), np.ones((m, 1))], axis=1)
        bounds = np.sort(bounds, axis=1)
        # The zero of f' on each of the three intervals between f'' zeros, all at once.
        lo, hi = bounds[:, :3].copy(), bounds[:, 1:].copy()
        g_lo, g_hi = self.df(lo), self.df(hi)
        change = (g_lo * g_hi < 0.0) & (hi > lo)
        turns = np.ones((m, 3))
        if change.any():
            rising = g_lo < 0.0
            for _ in range(BISECTION_STEPS):
                mid = 0.5 * (lo + hi)
                up = (self.df(mid) > 0.0) == rising
                hi = np.where(up, mid, hi)
                lo = np.where(up, lo, mid)
            turns = np.where(change, 0.5 * (lo + hi), 1.0)
        pieces = np.sort(np.concatenate([bounds, turns], axis=1), axis=1)
        values = np.stack([self.f(pieces[:, j]) for j in range(pieces.shape[1])], axis=1)
        over = np.abs(values) > self.limit[:, None]
        out = np.full(m, np.inf)
        out[over[:, 0]] = 0.0
        first = np.argmax(over, axis=1)
        crossing = over.any(axis=1) & ~over[:, 0]
        if crossing.any():
            rows = np.flatnonzero(crossing)
            j = first[rows]
            lo = pieces[rows, j - 1].copy()
            hi = pieces[rows, j].copy()
            side = np.sign(values[rows, j])
            limit = self.limit[rows]
            for _ in range(BISECTION_STEPS):
                mid = 0.5 * (lo + hi)
                beyond = side * self.f(mid, rows) > limit
                hi = np.where(beyond, mid, hi)
                lo = np.where(beyond, lo, mid)
            out[rows] = lo
        return out


class _Entries:
    """The (point, joint) entries that can exceed their limit for some u in (0, 1].

    ``plain``: flat indices whose f is a quadratic (exact sign, no Coulomb, qd = 0), with
    (s, v, d, L); ``smooth``: flat indices with a tanh term, with (c, F, a, v, d, L) and
    ``bound``, a lower bound of each one's exit (the envelope's).
    """

    def __init__(self, split: EffortSplit, limits: ArrayLike) -> None:
        limits = np.asarray(limits, dtype=float)
        friction = split.friction
        qd = split.qd
        self.shape = qd.shape
        L = np.broadcast_to(limits, self.shape)
        v = friction.viscous * qd
        d = split.inertial
        coulomb = np.broadcast_to(friction.coulomb, self.shape)
        eps = friction.sign_epsilon
        static = split.gravity + (0.0 if eps > 0.0 else coulomb * np.sign(qd))
        # For u in (0, 1], |f(u)| <= |static| + |tanh term at u = 1| + |v| + |d|: entries
        # whose bound is within the limit cannot exit (most of them, far from every limit).
        reach = np.abs(static) + np.abs(v) + np.abs(d)
        if eps > 0.0:
            reach = reach + coulomb * np.abs(np.tanh(qd / eps))
        near = np.isfinite(L) & (reach > L)
        smooth = near & (eps > 0.0) & (coulomb > 0.0) & (qd != 0.0)
        plain = near & ~smooth
        self.plain = np.flatnonzero(plain)
        self.plain_terms = (static[plain], v[plain], d[plain], L[plain])
        self.smooth = np.flatnonzero(smooth)
        self.smooth_terms = (split.gravity[smooth], coulomb[smooth],
                             qd[smooth] / eps if eps > 0.0 else qd[smooth], v[smooth],
                             d[smooth], L[smooth])
        if self.smooth.size:
            c, F, a, vs, ds, Ls = self.smooth_terms
            top = c + F * np.tanh(a)
            self.bound = np.minimum(_quadratic_exit(c, vs, ds, Ls),
                                    _quadratic_exit(top, vs, ds, Ls))
        else:
            self.bound = np.zeros(0)

    def plain_exits(self) -> NDArray[np.float64]:
        """Return u_exit of the plain entries."""
        return _quadratic_exit(*self.plain_terms)

    def smooth_exits(self, rows: NDArray[np.intp]) -> NDArray[np.float64]:
        """Return u_exit in [0, 1] (+inf: none) of the smooth entries ``rows``."""
        c, F, a, v, d, L = (x[rows] for x in self.smooth_terms)
        return _Smooth(c, F * np.sign(a), np.abs(a), v, d, L).exits()


def exit_points(split: EffortSplit, limits: ArrayLike) -> NDArray[np.float64]:
    """Return u_exit in [0, 1] per (point, joint), shape (N, n) (+inf: none in (0, 1]).

    Args:
        split: The parts of tau along the trajectory.
        limits: Effort limit per joint (+inf: none) [N·m or N].
    """
    entries = _Entries(split, limits)
    out = np.full(entries.shape, np.inf)
    flat = out.reshape(-1)
    flat[entries.plain] = entries.plain_exits()
    rows = np.flatnonzero(entries.bound <= 1.0)
    if rows.size:
        flat[entries.smooth[rows]] = entries.smooth_exits(rows)
    out[out > 1.0] = np.inf
    return out


#: Smooth entries :func:`first_exit` solves first (those of the lowest bounds).
BATCH = 64


def first_exit(split: EffortSplit, limits: ArrayLike) -> Tuple[float, int]:
    """Return (min u_exit over all entries, its flat index) (+inf, -1 when none in (0, 1]).

    The smooth entries are solved in batches in the order of their lower bounds, until the
    next bound is no smaller than the best exit found: the same minimum as
    :func:`exit_points`, usually from a few entries.
    """
    entries = _Entries(split, limits)
    best, where = np.inf, -1
    if entries.plain.size:
        exits = entries.plain_exits()
        k = int(np.argmin(exits))
        best, where = float(exits[k]), int(entries.plain[k])
    order = np.argsort(entries.bound)
    order = order[entries.bound[order] <= min(best, 1.0)]
    done = 0
    while done < order.size and entries.bound[order[done]] < best:
        # The lowest bounds first, then every entry whose bound is below the best exit.
        size = BATCH if done == 0 else int(np.searchsorted(entries.bound[order], best)) - done
        rows = order[done:done + max(size, 1)]
        done += rows.size
        exits = entries.smooth_exits(rows)
        k = int(np.argmin(exits))
        if exits[k] < best:
            best, where = float(exits[k]), int(entries.smooth[rows[k]])
    if best > 1.0:
        return np.inf, -1
    return best, where


def time_scale(split: EffortSplit, limits: ArrayLike) -> TimeScale:
    """Return the smallest k >= 1 such that the trajectory stretched by any k' >= k fits.

    Exactly 1 when no effort leaves its limit for any stretch >= 1; +inf when the static
    part exceeds a limit; otherwise the exact value times (1 + :data:`MARGIN`).
    """
    u_min, flat = first_exit(split, limits)
    if flat < 0:
        return TimeScale(1.0)
    i, j = divmod(flat, split.qd.shape[1])
    if u_min <= 0.0:
        return TimeScale(math.inf, i, j)
    return TimeScale((1.0 / u_min) * (1.0 + MARGIN), i, j)


@dataclasses.dataclass(frozen=True)
class TrajectoryCheck:
    """The verdict on one trajectory's efforts against the effort limits.

    Attributes:
        level: :data:`OK`, :data:`WARN` or :data:`ERROR`.
        message: One line saying what was found.
        points: Number of points.
        worst_joint: The joint with the largest |effort| / limit ('' if none is limited).
        worst_point: Its 0-based point index.
        worst_time: Its time from start [s].
        worst_ratio: max |effort| / limit over the trajectory (0 if no joint is limited).
        time_scale: The :class:`TimeScale` of the trajectory.
        duration: Time from the first point to the last [s].
    """

    level: int
    message: str
    points: int
    worst_joint: str
    worst_point: int
    worst_time: float
    worst_ratio: float
    time_scale: TimeScale
    duration: float

    def values(self) -> List[Tuple[str, str]]:
        """Return the (key, value) pairs of the check, values as text."""
        return [('points', str(self.points)), ('worst_joint', self.worst_joint),
                ('worst_point', str(self.worst_point)),
                ('worst_time', repr(self.worst_time)),
                ('worst_ratio', repr(self.worst_ratio)),
                ('time_scale', repr(float(self.time_scale.k))),
                ('duration', repr(self.duration))]


def limit_ratios(efforts: NDArray[np.float64], limits: ArrayLike) -> NDArray[np.float64]:
    """Return |effort| / limit per (point, joint); 0 where the joint has no limit."""
    limits = np.asarray(limits, dtype=float)
    ratio = np.zeros(efforts.shape)
    limited = np.isfinite(limits)
    ratio[:, limited] = np.abs(efforts[:, limited]) / limits[limited]
    return ratio


def check(trajectory: Trajectory, split: EffortSplit, limits: ArrayLike,
          warn_ratio: float, efforts: Optional[NDArray[np.float64]] = None) -> TrajectoryCheck:
    """Judge a trajectory's efforts against the limits and find its time scale.

    Args:
        trajectory: The trajectory (its times and joint names).
        split: Its efforts' parts (:meth:`PathDynamics.split`).
        limits: Effort limit per joint (+inf: none) [N·m or N].
        warn_ratio: WARN above this share of a limit (ERROR above 1).
        efforts: ``split.efforts()`` if already computed.
    """
    limits = np.asarray(limits, dtype=float)
    efforts = split.efforts() if efforts is None else efforts
    ratio = limit_ratios(efforts, limits)
    flat = int(np.argmax(ratio))
    i, j = divmod(flat, ratio.shape[1])
    worst = float(ratio[i, j])
    t = trajectory.t
    scale = time_scale(split, limits)
    limited = bool(np.isfinite(limits).any())
    joint = trajectory.joints[j] if limited else ''
    where = f'(point {i}, t = {t[i]:.3f} s)'
    if not limited:
        level, text = OK, 'no joint has an effort limit: nothing to check'
    elif worst > 1.0:
        level = ERROR
        text = f'exceeds the effort limit of {joint}: {100.0 * worst:.1f} % {where}'
    elif worst > warn_ratio:
        level = WARN
        text = (f'within the effort limits, above {100.0 * warn_ratio:.0f} % of one: '
                f'{joint} at {100.0 * worst:.1f} % {where}')
    else:
        level = OK
        text = f'within the effort limits: worst {joint} at {100.0 * worst:.1f} % {where}'
    text += _scale_text(scale, trajectory, worst > 1.0)
    return TrajectoryCheck(level, text, trajectory.points, joint, i, float(t[i]), worst, scale,
                           trajectory.duration)


def _scale_text(scale: TimeScale, trajectory: Trajectory, over: bool) -> str:
    k = scale.k
    if k == 1.0:
        return ''
    joint = trajectory.joints[scale.joint]
    if math.isinf(k):
        return (f'; no uniform slow-down fits: gravity, Coulomb friction and payload alone '
                f'exceed the limit of {joint} at point {scale.point}')
    if over:
        return f'; fits when slowed down uniformly by time_scale {k:.4g}'
    return (f'; slowed down by less than {k:.4g} it would exceed the limit of {joint} at '
            f'point {scale.point} (time_scale {k:.4g})')


def fitted_efforts(split: EffortSplit, limits: ArrayLike,
                   k: float) -> Tuple[float, NDArray[np.float64]]:
    """Return (k', efforts at k'), k' >= k the first stretch whose efforts check within limits.

    k' is k, or k with up to three growing margins if round-off leaves an effort a hair over
    its limit.

    Raises:
        ValueError: no such k' (k is not a valid time scale of ``split``).
    """
    limits = np.asarray(limits, dtype=float)
    for margin in (0.0, 1e-9, 1e-7, 1e-5):
        stretch = k * (1.0 + margin)
        efforts = split.efforts(stretch)
        if (limit_ratios(efforts, limits) <= 1.0).all():
            return stretch, efforts
    raise ValueError(f'the efforts stretched by {k} are not within the limits')
