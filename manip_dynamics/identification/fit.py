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


"""Weighted least squares of the base parameters, from normal equations accumulated by chunks.

The fit never stacks the regressor of a whole recording: :class:`NormalEquations`
adds, chunk by chunk, each joint's A_j = W_j^T W_j, b_j = W_j^T y_j and y_j^T y_j (W_j
the rows of joint j of the base regressor Y_b, y_j its measured torque less tau_known),
a p x p matrix per joint whatever the length of the recording. From these alone:

1. ordinary least squares theta_0 = (sum A_j)^-1 sum b_j, and each joint's residual
   variance s_j^2 = |y_j - W_j theta_0|^2 / (N_j - p N_j / sum N_j), N_j its rows;
2. weighted least squares with weights 1 / s_j^2 (joints whose torque sensors or
   models differ in noise count by their own noise; Gautier & Poignet, "Extended Kalman
   filtering and weighted least squares dynamic identification of robot", 2001):
   theta = A_w^-1 b_w, A_w = sum A_j / s_j^2, b_w = sum b_j / s_j^2, with covariance
   A_w^-1 times the reduced chi-square of the weighted residual; s_j is taken again
   from the weighted fit's residual, :data:`REWEIGHTING` times (the first pass
   overstates a precise joint's noise with the noisy joints' parameter error).

The condition number is that of the weighted base regressor with its columns scaled to
unit norm: it does not depend on the units of the parameters, and it is large when
the motion does not tell some combination of base parameters apart from the others.
The residuals of filtered, decimated samples are not quite independent, so the
standard deviations are a lower bound.
"""

import dataclasses
from typing import Optional
from typing import Sequence
from typing import Tuple

import numpy as np
from numpy.typing import NDArray
import scipy.linalg

from manip_dynamics.identification.errors import IdentificationError

#: Smallest residual standard deviation of a joint, relative to its RMS torque.
RELATIVE_FLOOR = 1e-6
#: Weighted passes after the ordinary least squares.
REWEIGHTING = 3


class NormalEquations:
    """Per-joint normal equations of y = W theta, accumulated chunk by chunk.

    Args:
        n: Number of joints (rows per sample).
        p: Number of base parameters (columns).
    """

    def __init__(self, n: int, p: int):
        self.n = n
        self.p = p
        self.A = np.zeros((n, p, p))
        self.b = np.zeros((n, p))
        self.yy = np.zeros(n)
        self.rows = np.zeros(n, dtype=np.int64)

    @property
    def count(self) -> int:
        """Number of samples of the joint with the most rows."""
        return int(self.rows.max())

    def add(self, W: NDArray[np.float64], y: NDArray[np.float64],
            use: Optional[NDArray[np.bool_]] = None) -> None:
        """Add N samples: W (N x n x p) and y (N x n); ``use`` (N x n) masks out rows."""
        if use is not None:
            W = W * use[:, :, None]
            y = y * use
        self.A += np.einsum('kjp,kjq->jpq', W, W)
        self.b += np.einsum('kjp,kj->jp', W, y)
        self.yy += np.einsum('kj,kj->j', y, y)
        self.rows += W.shape[0] if use is None else np.count_nonzero(use, axis=0)

    def residual_squares(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return |y_j - W_j theta|^2 per joint."""
        rss = self.yy - 2.0 * self.b @ theta + np.einsum('p,jpq,q->j', theta, self.A, theta)
        return np.maximum(rss, 0.0)


@dataclasses.dataclass(frozen=True)
class Fit:
    """A weighted least-squares fit of the base parameters.

    Attributes:
        theta: The base parameters.
        covariance: Their covariance (p x p).
        sigma: Each joint's residual standard deviation of the first pass [N·m], the
            inverse square root of its weight.
        weighted_A: A_w = sum_j A_j / sigma_j^2.
        weighted_b: b_w = sum_j b_j / sigma_j^2.
        condition: Condition number of the weighted, column-scaled base regressor.
        weakest: The unit direction (p,) of base parameter space the data determine least.
        samples: Samples used (of the joint with the most rows).
    """

    theta: NDArray[np.float64]
    covariance: NDArray[np.float64]
    sigma: NDArray[np.float64]
    weighted_A: NDArray[np.float64]
    weighted_b: NDArray[np.float64]
    condition: float
    weakest: NDArray[np.float64]
    samples: int

    @property
    def std(self) -> NDArray[np.float64]:
        """Standard deviation of each base parameter."""
        return np.sqrt(np.maximum(np.diag(self.covariance), 0.0))

    @property
    def relative_std(self) -> NDArray[np.float64]:
        """Standard deviation over |value| per base parameter (inf for a zero value)."""
        with np.errstate(divide='ignore', invalid='ignore'):
            return np.where(self.theta != 0.0, self.std / np.abs(self.theta), np.inf)


def _scaled(A: NDArray[np.float64]) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return (D, D A D) with D scaling A's diagonal to ones (zero columns kept at 0)."""
    diagonal = np.diag(A).copy()
    scale = np.where(diagonal > 0.0, 1.0 / np.sqrt(np.where(diagonal > 0.0, diagonal, 1.0)),
                     0.0)
    return scale, A * scale[:, None] * scale[None, :]


def condition_of(A: NDArray[np.float64]) -> Tuple[float, NDArray[np.float64]]:
    """Return (condition number, least determined unit direction) of normal equations A.

    The condition number is that of the regressor W with A = W^T W, its columns scaled
    to unit norm: sqrt of the eigenvalue ratio of the scaled A (inf when a column is
    zero or the columns are dependent).
    """
    scale, S = _scaled(A)
    values, vectors = np.linalg.eigh(S)
    weakest = vectors[:, 0] * np.where(scale > 0.0, scale, 1.0)
    weakest /= np.linalg.norm(weakest)
    if np.any(scale == 0.0):
        weakest = (scale == 0.0).astype(float)
        return np.inf, weakest / np.linalg.norm(weakest)
    if values[0] <= values[-1] * 1e-15:
        return np.inf, weakest
    return float(np.sqrt(values[-1] / values[0])), weakest


def _solve(A: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    scale, S = _scaled(A)
    return scale * scipy.linalg.solve(S, scale * b, assume_a='pos')


def least_determined(direction: NDArray[np.float64], names: Sequence[str], count: int = 3) -> str:
    """Return the names of the base parameters that weigh most in a direction."""
    order = np.argsort(-np.abs(direction))[:count]
    return ', '.join(names[k] for k in order if abs(direction[k]) > 0.1) or names[order[0]]


def weighted_least_squares(equations: NormalEquations, max_condition: float,
                           names: Sequence[str]) -> Fit:
    """Fit the base parameters by OLS, then WLS with per-joint weights (module doc).

    Args:
        equations: The accumulated normal equations.
        max_condition: Refuse data whose condition number is larger.
        names: The base parameters' names, for the message of a refusal.

    Raises:
        IdentificationError: fewer equations than parameters, or a condition number
            above ``max_condition`` (naming the least determined base parameters).
    """
    n, p = equations.n, equations.p
    N = equations.count
    rows = equations.rows
    if rows.sum() < 2 * p:
        raise IdentificationError(f'too few samples: {int(rows.sum())} equations ({n} joints) '
                                  f'for {p} base parameters; record a longer motion')
    A = equations.A.sum(axis=0)
    condition, weakest = condition_of(A)
    if not condition <= max_condition:
        raise IdentificationError(
            f'the data do not excite the parameters: condition number {condition:.3g} is '
            f'above the limit {max_condition:.3g} (least determined: '
            f'{least_determined(weakest, names)}); record a richer motion, e.g. with '
            'dynamics_excitation')
    theta = _solve(A, equations.b.sum(axis=0))
    dof = np.maximum(rows - p * rows / max(int(rows.sum()), 1), 1.0)
    # A residual below 1e-6 of the joint's RMS torque is rounding (|y|^2 - 2 theta b +
    # theta A theta cancels): exact data are then weighted by their torque scale.
    floor = np.maximum(RELATIVE_FLOOR ** 2 * equations.yy / np.maximum(rows, 1), 1e-300)
    for _ in range(REWEIGHTING):
        variance = equations.residual_squares(theta) / dof
        weights = 1.0 / np.maximum(variance, floor)
        A_w = np.einsum('j,jpq->pq', weights, equations.A)
        b_w = weights @ equations.b
        theta = _solve(A_w, b_w)
    chi2 = float(weights @ equations.residual_squares(theta)) / max(int(rows.sum()) - p, 1)
    scale, S = _scaled(A_w)
    covariance = scipy.linalg.inv(S) * scale[:, None] * scale[None, :] * chi2
    condition_w, weakest_w = condition_of(A_w)
    return Fit(theta, covariance, np.sqrt(1.0 / weights), A_w, b_w, condition_w, weakest_w,
               N)
