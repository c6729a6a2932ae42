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


"""Physically consistent link parameters that reproduce the identified base parameters.

The base parameters theta of a weighted least-squares fit can belong to no real arm
(a link with a negative mass or an inertia outside the triangle inequalities), and a
model with such links cannot be served. A set of ten parameters is the inertia of a
mass distribution exactly when its pseudo-inertia matrix

    J = [[Sigma, h], [h^T, m]],   Sigma = tr(I)/2 1 - I,   h = m c,

is positive semi-definite (Wensing, Kim, Slotine, "Linear matrix inequalities for
physically consistent inertial parameter identification", IEEE RA-L 2017); J >= eps 1
gives m > 0, the inertia about the CoM positive definite and strictly within the
triangle inequalities. :func:`consistent_parameters` solves, with cvxpy and Clarabel,

    min over pi  (K pi - theta)^T A_w (K pi - theta)  +  gamma sum_i D(J_i, J_i,nominal)
    s.t.         J_i(pi) >= eps_i 1 for each moving body,  F_v >= 0,  F_s >= 0,

where the first term is the weighted data misfit of the base parameters (A_w the
fit's weighted normal matrix: a deviation costs its chi-square, so determined
directions follow the data and uncertain ones may move within their uncertainty),
and D(J, J0) = -log det(J J0^-1) + tr(J0^-1 J) - 4, the log-determinant (Bregman)
divergence of pseudo-inertias (Lee, Wensing, Park, "Geometric robot dynamic
identification: a convex programming approach", IEEE T-RO 2020), keeps every direction
the data leave open (the null space of K and poorly excited combinations) as close to
the nominal link as the constraints allow. D does not depend on units or on the frame
the link is described in, and grows without bound as J loses rank, so the result is
strictly consistent. A nominal link that is itself inconsistent or massless is
replaced, as the prior only, by the nearest well-conditioned pseudo-inertia.
"""

import dataclasses
import time
from typing import List
from typing import Tuple

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray

from manip_dynamics.core.values import FloatSequence
from manip_dynamics.identification.errors import IdentificationError

#: Weight gamma of the prior: a 100 % change along one undetermined direction costs
#: about as much as a one-sigma misfit of the data.
PRIOR_WEIGHT = 1.0
#: J_i >= EPSILON times the largest eigenvalue of the prior's pseudo-inertia.
EPSILON = 1e-6
#: Smallest eigenvalue of a prior pseudo-inertia, relative to its largest.
PRIOR_FLOOR = 1e-3
#: Largest misfit of the pseudo-inertia constraint accepted in the solution.
TOLERANCE = 1e-9


def pseudo_inertia(params: FloatSequence) -> NDArray[np.float64]:
    """Return the 4 x 4 pseudo-inertia J of one body's ten parameters (module doc).

    Args:
        params: (m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz), the inertia about the
            body frame's origin [kg, kg·m, kg·m^2].
    """
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = (float(x) for x in params)
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    J = np.empty((4, 4))
    J[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    J[:3, 3] = J[3, :3] = (hx, hy, hz)
    J[3, 3] = m
    return J


def _pseudo_inertia_map() -> NDArray[np.float64]:
    """Return the 16 x 10 matrix M with vec(J) = M params (row-major vec)."""
    M = np.zeros((16, 10))
    for k in range(10):
        unit = np.zeros(10)
        unit[k] = 1.0
        M[:, k] = pseudo_inertia(unit).reshape(-1)
    return M


def link_problems(params: NDArray[np.float64]) -> List[str]:
    """Say what makes one body's parameters inconsistent (empty when consistent).

    Checks the mass, the inertia about the CoM positive definite and its principal
    moments within the strict triangle inequalities.
    """
    m = float(params[0])
    if not m > 0.0:
        return [f'mass {m:.4g} kg is not positive']
    c = params[1:4] / m
    ixx, ixy, iyy, ixz, iyz, izz = params[4:10]
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    at_com = inertia - m * (float(c @ c) * np.eye(3) - np.outer(c, c))
    moments = np.linalg.eigvalsh(at_com)
    problems = []
    if not moments[0] > 0.0:
        problems.append(f'inertia about the CoM not positive definite (principal moments '
                        f'{", ".join(f"{x:.3g}" for x in moments)} kg·m^2)')
    elif not moments[0] + moments[1] > moments[2]:
        problems.append('principal moments outside the triangle inequality '
                        f'({moments[0]:.3g} + {moments[1]:.3g} <= {moments[2]:.3g} kg·m^2)')
    return problems


@dataclasses.dataclass(frozen=True)
class ConsistentFit:
    """The consistent parameters and how they were reached.

    Attributes:
        pi: All parameters (links, then F_v, then F_s), :class:`Regressor` column order.
        status: The solver's status.
        seconds: Solve time [s] (building the problem included).
        misfit: (K pi - theta)^T A_w (K pi - theta), the data misfit in chi-square units.
        divergence: Per body, D(J_i, J_i,prior).
    """

    pi: NDArray[np.float64]
    status: str
    seconds: float
    misfit: float
    divergence: Tuple[float, ...]


def _prior(J: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return a well-conditioned pseudo-inertia near J (J itself when it is one)."""
    J = 0.5 * (J + J.T)
    values, vectors = np.linalg.eigh(J)
    top = max(float(values[-1]), 1e-6)
    values = np.maximum(values, PRIOR_FLOOR * top)
    return (vectors * values) @ vectors.T


def divergence(J: NDArray[np.float64], J0: NDArray[np.float64]) -> float:
    """Return D(J, J0) = -log det(J J0^-1) + tr(J0^-1 J) - 4 (inf if J is not PD)."""
    sign, logdet = np.linalg.slogdet(J)
    sign0, logdet0 = np.linalg.slogdet(J0)
    if sign <= 0 or sign0 <= 0:
        return np.inf
    return float(-(logdet - logdet0) + np.trace(np.linalg.solve(J0, J)) - 4.0)


def consistent_parameters(K: NDArray[np.float64], theta: NDArray[np.float64],
                          A_w: NDArray[np.float64], nominal: NDArray[np.float64], n: int,
                          prior_weight: float = PRIOR_WEIGHT) -> ConsistentFit:
    """Solve the problem of the module doc.

    Args:
        K: p x P map from parameters to base parameters (:class:`BaseParameters`).
        theta: The identified base parameters (p,).
        A_w: Their weighted normal matrix (p x p), the inverse of their covariance up
            to the residual's scale.
        nominal: The nominal parameters (P,), for the prior of each body.
        n: Number of joints (bodies).
        prior_weight: gamma.

    Raises:
        IdentificationError: the solver reached no solution, or its links are not
            strictly consistent (``input_error`` False).
    """
    start = time.monotonic()
    P = K.shape[1]
    pi = cp.Variable(P)
    # A_w = L L^T: the misfit is |L^T (K pi - theta)|^2.
    scale = np.sqrt(np.maximum(np.diag(A_w), 1e-300))
    L = np.linalg.cholesky(A_w / np.outer(scale, scale)) * scale[:, None]
    misfit = cp.sum_squares(L.T @ (K @ pi - theta))
    M = _pseudo_inertia_map()
    priors = [_prior(pseudo_inertia(nominal[10 * i:10 * i + 10])) for i in range(n)]
    constraints = [pi[10 * n:] >= 0.0]
    prior_terms = []
    for i in range(n):
        J = cp.Variable((4, 4), symmetric=True)
        constraints.append(cp.vec(J, order='C') == M @ pi[10 * i:10 * i + 10])
        eps = EPSILON * float(np.linalg.eigvalsh(priors[i])[-1])
        constraints.append(J >> eps * np.eye(4))
        inverse = np.linalg.inv(priors[i])
        prior_terms.append(-cp.log_det(J) + cp.trace(inverse @ J))
    problem = cp.Problem(cp.Minimize(misfit + prior_weight * cp.sum(prior_terms)),
                         constraints)
    try:
        problem.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as err:
        raise IdentificationError(f'the consistent fit failed: Clarabel: {err}',
                                  input_error=False) from err
    status = str(problem.status)
    if pi.value is None or status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise IdentificationError(
            f'no physically consistent fit was reached (solver status {status}); the '
            'identified base parameters are not written', input_error=False)
    result = np.asarray(pi.value, dtype=float).copy()
    result[10 * n:] = np.maximum(result[10 * n:], 0.0)
    problems = []
    for i in range(n):
        problems += [f'link {i + 1}: {p}' for p in link_problems(result[10 * i:10 * i + 10])]
    if problems:
        raise IdentificationError(
            f'no physically consistent fit was reached ({"; ".join(problems)}; solver '
            f'status {status})', input_error=False)
    delta = K @ result - theta
    divergences = tuple(divergence(pseudo_inertia(result[10 * i:10 * i + 10]), priors[i])
                        for i in range(n))
    return ConsistentFit(result, status, time.monotonic() - start,
                         float(delta @ A_w @ delta), divergences)
