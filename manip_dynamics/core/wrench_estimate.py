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


"""The end-effector wrench from external joint torques, or why it cannot be had.

tau_ext = J^T h_e (h_e exerted BY the end effector, at its frame's origin,
base axes; :mod:`manip_dynamics.core.wrench`) is inverted by damped least
squares, from the singular value decomposition J = U diag(sigma) V^T
(J: 6 x n, linear rows first):

    h = (J J^T + lambda^2 I)^-1 J tau_ext
      = sum_i u_i sigma_i / (sigma_i^2 + lambda^2) v_i^T tau_ext.

With lambda = 0 and J of full row rank it is the exact least-squares
solution of J^T h = tau_ext. A wrench direction u with J^T u = 0 causes no
joint torque at all: no estimator can see it. When J has fewer than 6
singular values above ``rcond`` times the largest (fewer than 6 joints, or a
singular configuration) :func:`estimate_wrench` returns no wrench but a
reason naming those directions, in base axes at the end effector's origin:
the null space of J^T in reduced row-echelon form over the labels
force.x, force.y, force.z, torque.x, torque.y, torque.z, e.g. ``'torque.x'``
(a pure axis) or ``'force.x - 3.23 force.y + 2.11 torque.z'`` (those
components together load no joint); a single direction is also told
physically, e.g. 'a force along (0.296, -0.955, 0) on the line through
(-0.595, -0.184, 0.0442) m' (a push along that line is invisible). A caller
that knows some components are zero (a fingertip push carries no moment) may
ask for fewer ``directions``; the reason suggests such a subset (forces
alone, moments alone) when it would be observable.

``rcond`` defaults to 1e-2: on the Panda and the UR5 (largest singular value
about 2 m) it refuses poses where 0.1 N·m of torque error would become more
than about 5 N of force error. The estimate never holds NaN or Inf: an overflow
is refused with a reason.
"""

import math
from typing import Any
from typing import Optional
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray

from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.errors import NonFiniteError
from manip_dynamics.core.wrench import rotate_from_base
from manip_dynamics.core.wrench import WRENCH_LABELS

DEFAULT_RCOND = 1e-2
_PIVOT_MIN = 0.1
_SHOWN = 1e-2  # coefficients below this share of a row's largest are not printed


class WrenchEstimate:
    """The result of :func:`estimate_wrench`.

    Attributes:
        wrench: [f; mu] [N, N·m] the end effector exerts, at its origin, in base
            axes (components outside ``directions`` are 0), or None when not
            trustworthy.
        reason: '' when ``wrench`` is given, else why not (names the directions).
        unobservable: The unobservable directions as readable strings (empty if none).
        null_space: Orthonormal basis of those directions, one 6-vector per row.
        directions: The wrench components estimated (labels).
        sigma_min: Smallest singular value of J's selected rows [m or 1] (0 if
            fewer joints than directions).
        sigma_max: Largest singular value.
        condition: sigma_max / sigma_min (inf when sigma_min is 0).
        amplification: max_i sigma_i / (sigma_i^2 + lambda^2): the largest wrench
            error per unit of torque error [N/(N·m)], or inf when refused.
    """

    __slots__ = ('wrench', 'reason', 'unobservable', 'null_space', 'directions',
                 'sigma_min', 'sigma_max', 'condition', 'amplification')

    wrench: Optional[NDArray[np.float64]]
    reason: str
    unobservable: tuple[str, ...]
    null_space: NDArray[np.float64]
    directions: tuple[str, ...]
    sigma_min: float
    sigma_max: float
    condition: float
    amplification: float

    def __init__(self, **fields: Any) -> None:
        for name in self.__slots__:
            setattr(self, name, fields.get(name))

    @property
    def ok(self) -> bool:
        """True when a wrench is given."""
        return self.wrench is not None

    def in_axes(self, R: NDArray[np.float64]) -> Optional[NDArray[np.float64]]:
        """Return the wrench expressed in frame F's axes (R: F's orientation in base), or None.

        Only the axes change; the point of application stays the end effector's origin.
        """
        return None if self.wrench is None else rotate_from_base(self.wrench, R)

    def __repr__(self) -> str:
        if self.wrench is None:
            return f'WrenchEstimate(None, reason={self.reason!r})'
        return (f'WrenchEstimate({np.array2string(self.wrench, precision=4)}, '
                f'condition={self.condition:.3g})')


def _directions(directions: Optional[Sequence[str]]) -> tuple[int, ...]:
    if directions is None:
        return tuple(range(6))
    labels = [str(d) for d in directions]
    rows: list[int] = []
    for label in labels:
        if label not in WRENCH_LABELS or WRENCH_LABELS.index(label) in rows:
            raise InvalidParameterError('wrench directions', list(directions),
                                        f'distinct labels out of {list(WRENCH_LABELS)}')
        rows.append(WRENCH_LABELS.index(label))
    if not rows:
        raise InvalidParameterError('wrench directions', list(directions),
                                    'at least one label')
    return tuple(sorted(rows))


def describe_directions(basis: ArrayLike,
                        labels: Sequence[str] = WRENCH_LABELS) -> list[str]:
    """Write the span of some wrench directions as readable combinations of labels.

    Args:
        basis: m x k array of orthonormal rows spanning the directions
            (k = len(labels)).
        labels: Name of each of the k components.

    Returns:
        m strings, the rows of a reduced row-echelon form: each has a leading
        label with coefficient 1, absent from the others, e.g.
        ``'force.x - 0.35 torque.y'``. Leading labels are taken in label order
        when their weight is at least 0.1 (so no coefficient is huge), the
        largest remaining weight otherwise; coefficients below 1 % of a row's
        largest are left out.
    """
    M = np.array(basis, dtype=float, ndmin=2)
    m, k = M.shape
    pivots: list[int] = []
    for j in range(k):
        r = len(pivots)
        if r == m:
            break
        i = r + int(np.argmax(np.abs(M[r:, j])))
        if abs(M[i, j]) >= _PIVOT_MIN:
            _eliminate(M, r, i, j)
            pivots.append(j)
    while len(pivots) < m:
        r = len(pivots)
        rest = np.abs(M[r:])
        rest[:, pivots] = 0.0
        row, col = np.unravel_index(int(np.argmax(rest)), rest.shape)
        if rest[row, col] == 0.0:
            break
        _eliminate(M, r, r + int(row), int(col))
        pivots.append(int(col))
    out: list[str] = []
    for row in M[:len(pivots)]:
        big = float(np.abs(row).max())
        terms: list[str] = []
        for c, label in zip(row, labels):
            if abs(c) < _SHOWN * big:
                continue
            size = '' if abs(abs(c) - 1.0) < 5e-4 else f'{abs(c):.3g} '
            if not terms:
                terms.append(f'{"-" if c < 0 else ""}{size}{label}')
            else:
                terms.append(f'{"-" if c < 0 else "+"} {size}{label}')
        out.append(' '.join(terms))
    return out


def _eliminate(M: NDArray[np.float64], r: int, i: int, j: int) -> None:
    M[[r, i]] = M[[i, r]]
    M[r] /= M[r, j]
    for other in range(M.shape[0]):
        if other != r:
            M[other] -= M[other, j] * M[r]


def describe_screw(h: NDArray[np.float64], tol: float = 1e-3) -> str:
    """Say what a single wrench [f; mu] at the end-effector origin is, physically.

    Returns:
        'a moment about (ux, uy, uz)' for f = 0, 'a force along (dx, dy, dz) on
        the line through (px, py, pz) m' for a pure force (mu = p x f), else the
        same with its pitch mu.f / |f|^2 [m]; p is the point of the line nearest
        to the end-effector origin, relative to it, in base axes.
    """
    f, mu = np.asarray(h[:3], dtype=float), np.asarray(h[3:], dtype=float)
    nf, nm = float(np.linalg.norm(f)), float(np.linalg.norm(mu))
    if nf <= tol * nm:
        return f'a moment about ({_vec(mu / nm)})'
    p = np.cross(f, mu) / nf ** 2
    pitch = float(f @ mu) / nf ** 2
    text = f'a force along ({_vec(f / nf)}) on the line through ({_vec(p)}) m'
    if abs(pitch) > tol:
        text += f' with a moment of pitch {pitch:.3g} m'
    return text


def _vec(v: NDArray[np.float64]) -> str:
    return ', '.join(f'{x:.3g}' for x in np.where(np.abs(v) < 5e-4, 0.0, v))


def _observable(A: NDArray[np.float64], rcond: float) -> bool:
    k, n = A.shape
    if n < k:
        return False
    s = np.linalg.svd(A, compute_uv=False)
    return bool(s[0] > 0.0 and s[-1] > rcond * s[0])


def _refusal(A: NDArray[np.float64], rows: tuple[int, ...], rcond: float,
             null: NDArray[np.float64],
             why: str) -> tuple[NDArray[np.float64], tuple[str, ...], str]:
    full = np.zeros((null.shape[1], 6))
    full[:, rows] = null.T
    labels = [WRENCH_LABELS[i] for i in rows]
    unobservable = tuple(describe_directions(null.T, labels))
    reason = (f'{why}: no joint torque reveals the wrench direction(s) '
              f'[{"], [".join(unobservable)}] (end-effector origin, base axes)')
    if null.shape[1] == 1:
        reason += f', i.e. {describe_screw(full[0])}'
    for part, kind, other in ((range(0, 3), 'forces', 'moment'),
                              (range(3, 6), 'moments', 'force')):
        subset = [i for i in rows if i in part]
        if subset and len(subset) < len(rows):
            sub = [rows.index(i) for i in subset]
            if _observable(A[sub], rcond):
                reason += (f'; the {kind} alone are observable if the {other} is known '
                           f'to be zero (directions {[WRENCH_LABELS[i] for i in subset]})')
    return full, unobservable, reason


def estimate_wrench(J: ArrayLike, tau_ext: ArrayLike, damping: float = 0.0,
                    rcond: float = DEFAULT_RCOND,
                    directions: Optional[Sequence[str]] = None) -> WrenchEstimate:
    """Estimate the wrench h_e the end effector exerts from tau_ext = J^T h_e.

    Args:
        J: End-effector geometric Jacobian in base axes, 6 x n, linear rows first.
        tau_ext: External joint torques [N·m], shape (n,) (e.g. the observer's).
        damping: lambda of the damped least squares [m or 1], >= 0; 0 is exact
            least squares. It bounds the amplification by 1 / (2 lambda) and
            biases each direction by lambda^2 / (sigma^2 + lambda^2).
        rcond: A singular value of the selected rows of J at or below rcond
            times the largest makes its direction unobservable; in [0, 1).
        directions: Labels of the components to estimate (default all six,
            see :data:`~manip_dynamics.core.wrench.WRENCH_LABELS`); the others
            are assumed zero.

    Returns:
        WrenchEstimate: a wrench, or None with the reason and the directions.

    Raises:
        DimensionError: J not 6 x n or tau_ext not of length n.
        NonFiniteError: NaN or Inf in J or tau_ext.
        InvalidParameterError: damping, rcond or directions out of range.
    """
    J = np.asarray(J, dtype=float)
    if J.ndim != 2 or J.shape[0] != 6:
        raise DimensionError('J (end-effector Jacobian)', J.shape, '(6, n)')
    n = J.shape[1]
    tau = np.asarray(tau_ext, dtype=float)
    if tau.shape != (n,):
        raise DimensionError('tau_ext', tau.shape, (n,))
    for what, x in (('J (end-effector Jacobian)', J), ('tau_ext', tau)):
        if not np.isfinite(x).all():
            raise NonFiniteError(what, int(np.flatnonzero(~np.isfinite(x.reshape(-1)))[0]))
    lam = float(damping)
    if not math.isfinite(lam) or lam < 0.0:
        raise InvalidParameterError('wrench_estimate_damping', damping,
                                    'must be finite and >= 0')
    rcond = float(rcond)
    if not 0.0 <= rcond < 1.0:
        raise InvalidParameterError('rcond', rcond, 'must be in [0, 1)')
    rows = _directions(directions)
    k = len(rows)
    A = J if k == 6 else J[list(rows)]
    # Scaling keeps the SVD and sigma^2 away from overflow for any finite input.
    scale = float(np.abs(A).max()) if n else 0.0
    result = WrenchEstimate(directions=tuple(WRENCH_LABELS[i] for i in rows),
                            unobservable=(), null_space=np.zeros((0, 6)), reason='')
    if scale == 0.0:
        result.sigma_min = result.sigma_max = 0.0
        result.condition = result.amplification = math.inf
        null = np.eye(k)
        result.null_space, result.unobservable, result.reason = _refusal(
            A, rows, rcond, null, 'J is zero here')
        return result
    # The full U is needed only for the extra null directions when n < k.
    U, s, Vt = np.linalg.svd(A / scale, full_matrices=n < k)
    s = s * scale
    rank = int(np.count_nonzero(s > rcond * s[0]))
    result.sigma_max = float(s[0])
    result.sigma_min = float(s[-1]) if s.size == k else 0.0
    result.condition = (result.sigma_max / result.sigma_min if result.sigma_min > 0.0
                        else math.inf)
    if rank < k:
        if n < k:
            why = f'only {n} joint(s) for {k} wrench direction(s)'
        else:
            why = (f'singular configuration: singular value {s[rank]:.3g} <= rcond '
                   f'{rcond:g} x largest {s[0]:.3g}')
        result.amplification = math.inf
        result.null_space, result.unobservable, result.reason = _refusal(
            A, rows, rcond, U[:, rank:], why)
        return result
    coef = 1.0 / (s + lam * (lam / s))
    result.amplification = float(coef.max())
    t_scale = float(np.abs(tau).max())
    h = np.zeros(6)
    if t_scale > 0.0:
        with np.errstate(over='ignore', invalid='ignore'):
            sel = U @ (coef * (Vt @ (tau / t_scale))) * t_scale
        if not np.isfinite(sel).all():
            result.amplification = math.inf
            result.reason = 'the wrench overflows the floating-point range (|tau_ext| too large)'
            return result
        h[list(rows)] = sel
    result.wrench = h
    return result
