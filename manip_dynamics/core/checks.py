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

"""Identities the controllers rely on, checked at one state (the node's /diagnostics).

B(q) is positive definite, and Bdot - 2C is skew-symmetric, with Bdot from a
central difference of B along qd (the seed's property, independent of how
Pinocchio builds C).
"""

from typing import TYPE_CHECKING
from typing import TypedDict

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray

if TYPE_CHECKING:
    from manip_dynamics.core.model import DynamicsModel


class ModelChecks(TypedDict):
    """What :func:`model_checks` finds at one state."""

    b_min_eigenvalue: float
    b_positive_definite: bool
    skew_residual: float


def model_checks(model: 'DynamicsModel', q: ArrayLike, qd: ArrayLike,
                 eps: float = 1e-6) -> ModelChecks:
    """Check B(q) > 0 and Bdot - 2C skew at (q, qd).

    Returns:
        dict with ``b_min_eigenvalue`` [kg·m^2], ``b_positive_definite`` (bool) and
        ``skew_residual``: max |N + N^T| of N = Bdot - 2C, relative to 1 + max |C|.
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    B = model.inertia(q)
    eigenvalues = np.linalg.eigvalsh(B)
    C = model.coriolis_matrix(q, qd)
    Bdot = (model.inertia(q + eps * qd) - model.inertia(q - eps * qd)) / (2.0 * eps)
    N = Bdot - 2.0 * C
    return {
        'b_min_eigenvalue': float(eigenvalues[0]),
        'b_positive_definite': bool(eigenvalues[0] > 0.0),
        'skew_residual': float(np.abs(N + N.T).max() / (1.0 + np.abs(C).max())),
    }


def is_positive_definite(B: NDArray[np.float64], rtol: float = 1e-12) -> bool:
    """Say whether B is numerically positive definite (a Cholesky factor exists).

    Cheap enough per state (one Cholesky factorization): a False means forward
    dynamics, Lambda and anything else that solves with B is meaningless at this
    state.

    Args:
        B: Symmetric matrix, e.g. B(q) [kg·m^2] (only its lower triangle is read).
        rtol: Every Cholesky pivot squared must exceed rtol times the largest
            diagonal entry of B.

    Returns:
        False for a singular, indefinite or non-finite B.
    """
    try:
        L = np.linalg.cholesky(B)
    except np.linalg.LinAlgError:
        return False
    pivots = np.diagonal(L)
    scale = float(np.max(np.diagonal(B)))
    return bool(np.isfinite(pivots).all() and float(np.min(pivots)) ** 2 > rtol * scale)
