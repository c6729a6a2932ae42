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


"""Base parameters: the combinations of link parameters that joint torques determine.

Many columns of the regressor Y are zero for every motion (the mass of a body that
only turns about a vertical axis) or combinations of others (the inertia of one link
about an axis adds to the next one's). The base parameters theta = K pi are the
largest set of independent combinations: tau = Y pi = Y_b theta at every state, with
Y_b the independent columns. They are found on the structure alone, by a QR
decomposition with column pivoting of Y stacked at random states (positions within
the limits, random velocities and accelerations): rank-revealing, so exact
dependencies show as zero diagonal entries of R, whatever a recorded motion does
(Gautier, "Numerical calculation of the base inertial parameters of robots", 1991).
Which columns stand for a group is a choice: they are taken greedily in a preferred
order (:func:`preference`), and each dependent column is its exact combination of
independent ones, Y_dep = Y_ind beta, so that
theta = pi_ind + beta pi_dep: the name of a base parameter lists that combination,
e.g. ``Izz_2 + Iyy_3 + 0.0999 m_3``.

Whether a recording excites these combinations is a separate question (its
condition number, :mod:`manip_dynamics.identification.fit`).
"""

import dataclasses
from typing import Any
from typing import List
from typing import Sequence
from typing import Tuple

import numpy as np
from numpy.typing import NDArray
import scipy.linalg

from manip_dynamics.identification.errors import IdentificationError
from manip_dynamics.identification.regressor import LINK_PARAMETERS
from manip_dynamics.identification.regressor import Regressor

#: Random states stacked to find the structure.
STATES = 120
#: |R_kk| / |R_00| below this is a dependent column.
RANK_TOLERANCE = 1e-9
#: Coefficients of beta below this in magnitude are zeros (rounding of exact dependencies).
BETA_ZERO = 1e-9


@dataclasses.dataclass(frozen=True)
class BaseParameters:
    """The base parameters of a regressor: theta = K pi.

    Attributes:
        independent: Indices of the columns of Y that are Y_b, in parameter order.
        K: The p x P map from parameters pi to base parameters theta.
        names: One name per base parameter: its combination of parameters.
        terms: Per base parameter, the (coefficient, parameter name) of its combination.
        unidentifiable: Names of the parameters that enter no base parameter (no motion
            moves them: e.g. ``m_1`` of a joint about the vertical).
    """

    independent: NDArray[np.intp]
    K: NDArray[np.float64]
    names: Tuple[str, ...]
    terms: Tuple[Tuple[Tuple[float, str], ...], ...]
    unidentifiable: Tuple[str, ...]

    @property
    def size(self) -> int:
        """Number of base parameters p."""
        return int(self.independent.size)

    def columns(self, Y: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return Y_b, the base columns of Y (... x P -> ... x p)."""
        return Y[..., self.independent]

    def of(self, pi: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return theta = K pi."""
        return self.K @ pi


def _coefficient(value: float) -> str:
    return f'{value:.4g}'


def combination_name(terms: Sequence[Tuple[float, str]]) -> str:
    """Return a readable name of a combination: ``Izz_2 + Iyy_3 - 0.316 mz_3``."""
    text = ''
    for i, (value, name) in enumerate(terms):
        magnitude = abs(value)
        factor = '' if abs(magnitude - 1.0) < 1e-9 else _coefficient(magnitude) + ' '
        if i == 0:
            text = ('-' if value < 0 else '') + factor + name
        else:
            text += (' - ' if value < 0 else ' + ') + factor + name
    return text


def random_states(regressor: Regressor, count: int, rng: np.random.Generator) \
        -> Tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Return (q, qd, qdd), count x n, spread over the position limits (clipped to +-pi)."""
    lower, upper = regressor.model.position_limits
    lower = np.maximum(np.where(np.isfinite(lower), lower, -np.pi), -np.pi)
    upper = np.minimum(np.where(np.isfinite(upper), upper, np.pi), np.pi)
    upper = np.where(upper > lower, upper, lower + 2.0 * np.pi)
    n = regressor.n
    q = rng.uniform(lower, upper, size=(count, n))
    qd = rng.uniform(-2.0, 2.0, size=(count, n))
    qdd = rng.uniform(-5.0, 5.0, size=(count, n))
    return q, qd, qdd


def preference(regressor: Regressor) -> NDArray[np.intp]:
    """Return the column order in which independent columns are chosen first.

    Within every body: the products of inertia and Ixx, Izz, mx, my before Iyy, mz and
    m, bodies from the base outwards, then friction. A dependent column is expressed by
    the independent ones before it, so a distal body's Iyy, mz and m regroup into
    proximal parameters, as in the classical regrouping of revolute chains (``Izz_1 +
    Iyy_2``).
    """
    n = regressor.n
    first = [LINK_PARAMETERS.index(p) for p in ('Ixx', 'Ixy', 'Ixz', 'Iyz', 'Izz', 'mx', 'my')]
    last = [LINK_PARAMETERS.index(p) for p in ('Iyy', 'mz', 'm')]
    order = [10 * j + k for j in range(n) for k in first]
    order += [10 * j + k for j in range(n) for k in last]
    return np.array(order + list(range(10 * n, 12 * n)))


def base_parameters(regressor: Regressor, states: int = STATES,
                    seed: int = 0) -> BaseParameters:
    """Return the base parameters of ``regressor`` (module doc).

    The rank comes from a QR decomposition with column pivoting; the independent
    columns are chosen greedily in :func:`preference` order (a QR decomposition without
    pivoting of the columns in that order: a column whose R_kk vanishes is a
    combination of the columns before it), and the two must agree.

    Raises:
        IdentificationError: the dependencies found are not exact (an internal check:
            it means the rank decision failed).
    """
    q, qd, qdd = random_states(regressor, states, np.random.default_rng(seed))
    W = regressor.stack(q, qd, qdd).reshape(-1, regressor.size)
    norms = np.linalg.norm(W, axis=0)
    _, R, _ = scipy.linalg.qr(W, mode='economic', pivoting=True)
    diagonal = np.abs(np.diag(R))
    rank = int(np.count_nonzero(diagonal > RANK_TOLERANCE * diagonal[0]))
    order = preference(regressor)
    _, R = scipy.linalg.qr(W[:, order], mode='economic')
    kept = np.abs(np.diag(R)) > RANK_TOLERANCE * max(float(norms.max()), 1e-300)
    independent = np.sort(order[kept])
    dependent = np.setdiff1d(np.arange(regressor.size), independent)
    W_ind = W[:, independent]
    # lstsq's result is typed floating (of any precision): float64 here.
    beta: NDArray[np.floating[Any]] = np.zeros((independent.size, dependent.size))
    if dependent.size:
        beta = np.linalg.lstsq(W_ind, W[:, dependent], rcond=None)[0]
        misfit = np.linalg.norm(W[:, dependent] - W_ind @ beta, axis=0)
        exact = bool(np.all(misfit <= 1e-7 * (norms[dependent] + float(norms.max()))))
    else:
        exact = True
    if independent.size != rank or not exact:
        raise IdentificationError(
            'internal error: the base parameters found are not exact combinations '
            f'(rank {rank}, {independent.size} columns chosen); please report the model',
            input_error=False)
    beta[np.abs(beta) < BETA_ZERO] = 0.0
    K = np.zeros((rank, regressor.size))
    K[np.arange(rank), independent] = 1.0
    K[:, dependent] = beta
    names = regressor.names
    terms: List[Tuple[Tuple[float, str], ...]] = []
    for k in range(rank):
        row = [(1.0, names[independent[k]])]
        row += [(float(beta[k, j]), names[dependent[j]]) for j in range(dependent.size)
                if beta[k, j] != 0.0]
        terms.append(tuple(row))
    unused = tuple(names[j] for j in dependent if not np.any(K[:, j]))
    return BaseParameters(independent, K, tuple(combination_name(t) for t in terms),
                          tuple(terms), unused)
