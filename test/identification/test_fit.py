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


"""Weighted least squares from chunked normal equations, and the condition number."""

import numpy as np
import pytest

from checks import assert_allclose
from manip_dynamics.identification.errors import IdentificationError
from manip_dynamics.identification.fit import condition_of
from manip_dynamics.identification.fit import NormalEquations
from manip_dynamics.identification.fit import weighted_least_squares

NAMES = tuple(f'p{k}' for k in range(6))


def problem(seed=0, N=4000, n=3, p=6, sigma=(0.01, 0.1, 1.0)):
    rng = np.random.default_rng(seed)
    W = rng.standard_normal((N, n, p)) * np.array([1.0, 2.0, 0.5, 1.0, 3.0, 1.0])
    theta = rng.standard_normal(p)
    y = W @ theta + np.array(sigma) * rng.standard_normal((N, n))
    return W, y, theta


def test_chunks_equal_one_stack():
    """Accumulating by chunks, with rows left out, equals one least-squares problem."""
    W, y, _ = problem()
    use = np.random.default_rng(1).random(y.shape) > 0.2
    equations = NormalEquations(3, 6)
    for a in range(0, W.shape[0], 700):
        equations.add(W[a:a + 700], y[a:a + 700], use[a:a + 700])
    rows = use.reshape(-1)
    stacked = np.linalg.lstsq(W.reshape(-1, 6)[rows], y.reshape(-1)[rows], rcond=None)[0]
    A = equations.A.sum(axis=0)
    assert_allclose(np.linalg.solve(A, equations.b.sum(axis=0)), stacked, 1e-10, 'OLS')
    assert list(equations.rows) == list(use.sum(axis=0))


def test_weights_follow_each_joints_noise():
    """The weights are the joints' own noise levels; theta within its uncertainty."""
    W, y, theta = problem()
    equations = NormalEquations(3, 6)
    equations.add(W, y)
    fit = weighted_least_squares(equations, 1e3, NAMES)
    assert_allclose(fit.sigma / np.array([0.01, 0.1, 1.0]), np.ones(3), 0.05, 'sigma_j')
    assert np.all(np.abs(fit.theta - theta) < 5.0 * fit.std)
    # Weighting beats OLS on this data: the standard deviation is the precise joint's.
    A = equations.A.sum(axis=0)
    ols = np.linalg.solve(A, equations.b.sum(axis=0))
    assert np.abs(fit.theta - theta).max() < np.abs(ols - theta).max()


def test_condition_number_is_the_column_scaled_one():
    """condition_of(W^T W) is numpy's cond of W with unit-norm columns."""
    W, _, _ = problem()
    flat = W.reshape(-1, 6)
    scaled = flat / np.linalg.norm(flat, axis=0)
    assert condition_of(flat.T @ flat)[0] == pytest.approx(np.linalg.cond(scaled), rel=1e-9)


def test_unexcited_parameter_is_refused_by_name():
    """A parameter the data never move gives an infinite condition number, named."""
    W, y, _ = problem()
    W[:, :, 4] = 0.0
    equations = NormalEquations(3, 6)
    equations.add(W, y)
    with pytest.raises(IdentificationError, match='least determined: p4.*dynamics_excitation'):
        weighted_least_squares(equations, 1e3, NAMES)
    W[:, :, 4] = W[:, :, 2] * 2.0 + 1e-7 * W[:, :, 1]
    equations = NormalEquations(3, 6)
    equations.add(W, y)
    with pytest.raises(IdentificationError, match=r'condition number .* above the limit 1e\+03'):
        weighted_least_squares(equations, 1e3, NAMES)


def test_too_few_equations():
    """Fewer than two equations per parameter are refused."""
    W, y, _ = problem(N=3)
    equations = NormalEquations(3, 6)
    equations.add(W, y)
    with pytest.raises(IdentificationError, match='too few samples'):
        weighted_least_squares(equations, 1e3, NAMES)
