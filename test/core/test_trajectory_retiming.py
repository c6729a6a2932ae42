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

"""Time-optimal retiming: checked against the limits and against an independent solver.

The independent solver is the convex formulation of time-optimal path following
(Verscheure et al., "Time-optimal path tracking for robots: a convex optimization
approach", IEEE TAC 54(10), 2009) in cvxpy with Clarabel: b = sd^2 and a = sdd per
stage, tau = m(s) a + c(s) b + g(s) held within the limits at both ends of every stage,
minimising sum 2 ds / (sqrt(b_i) + sqrt(b_i+1)). Its path is scipy's BPoly through the
points' positions, velocities and accelerations and its dynamics Pinocchio's rnea on the
URDF with the payload welded on; it has no viscous friction (that term is not convex), so
the comparison runs with Coulomb friction only and viscous friction is checked for fit.
"""

import cvxpy as cp
import numpy as np
import pinocchio as pin
import pytest
from scipy.interpolate import BPoly

from checks import assert_allclose
from checks import PANDA_ARM
from checks import reference_model_from_urdf
from checks import welded_urdf
from manip_dynamics import DynamicsModel
from manip_dynamics.core.friction import Friction
from manip_dynamics.core.robot_model import urdf_from_file
from manip_dynamics.core.robot_model import urdf_path_from_robot_name
from manip_dynamics.core.trajectory import fit
from manip_dynamics.core.trajectory.efforts import PathDynamics
from manip_dynamics.core.trajectory.points import Trajectory
from manip_dynamics.core.trajectory.retiming import HermitePath
from manip_dynamics.core.trajectory.retiming import RetimingError
from manip_dynamics.core.trajectory.retiming import time_optimal
from trajectories import PANDA_A
from trajectories import PANDA_B
from trajectories import PANDA_COULOMB
from trajectories import PANDA_VISCOUS
from trajectories import rest_to_rest

MASS, COM = 3.0, (0.0, 0.0, 0.1)


def panda(viscous=PANDA_VISCOUS, eps=0.0, mass=MASS):
    """Return (model, PathDynamics) of the Panda with a payload and friction."""
    model = DynamicsModel.from_robot_name('panda')
    model.set_payload(mass, COM)
    return model, PathDynamics(model, Friction(viscous, PANDA_COULOMB, eps))


def planned(model, duration=0.6, count=31):
    """Return a fast planned move of the Panda (it exceeds the limits)."""
    return Trajectory(model.joint_names, *rest_to_rest(PANDA_A, PANDA_B, duration, count))


def reference_path(traj):
    """Return scipy's piecewise polynomial through the points' q, qd, qdd."""
    return BPoly.from_derivatives(traj.t, np.stack([traj.q, traj.qd, traj.qdd], axis=1))


def convex_duration(traj, limits, vmax, at_most_planned, grid=120):
    """Return the optimal duration by the convex formulation (no viscous friction).

    The path is at rest at both ends; sd there is 1 (the planned timing) when the retiming
    may not be faster than planned, else 0, as time_optimal chooses.
    """
    urdf = urdf_from_file(urdf_path_from_robot_name('panda'))
    reference = reference_model_from_urdf(welded_urdf(urdf, 'panda_hand', MASS, COM, (0,) * 6),
                                          PANDA_ARM)
    data = reference.createData()
    path = reference_path(traj)
    s = np.linspace(traj.t[0], traj.t[-1], grid)
    p, ps, pss = path(s), path.derivative()(s), path.derivative(2)(s)
    zero = np.zeros(7)
    g = np.array([pin.rnea(reference, data, p[i], zero, zero) for i in range(grid)])
    m = np.array([pin.rnea(reference, data, p[i], zero, ps[i]) for i in range(grid)]) - g
    c = np.array([pin.rnea(reference, data, p[i], ps[i], pss[i]) for i in range(grid)]) - g
    g = g + np.array(PANDA_COULOMB) * np.sign(ps)
    ds = np.diff(s)
    b = cp.Variable(grid, nonneg=True)
    a = cp.Variable(grid - 1)
    e = cp.Variable(grid, nonneg=True)
    end = 1.0 if at_most_planned else 0.0
    cons = [b[1:] == b[:-1] + 2 * cp.multiply(ds, a), b[0] == end, b[-1] == end,
            e <= cp.sqrt(b)]
    for lo, hi in ((slice(0, -1), slice(0, -1)), (slice(1, None), slice(1, None))):
        tau = cp.multiply(m[lo], a[:, None]) + cp.multiply(c[hi], b[hi][:, None]) + g[hi]
        cons += [tau <= limits, tau >= -limits]
    with np.errstate(divide='ignore'):
        bound = np.min(np.where(np.abs(ps) > 0, vmax / np.abs(ps), np.inf), axis=1) ** 2
    finite = np.isfinite(bound)
    cons.append(b[finite] <= bound[finite])
    if at_most_planned:
        cons.append(b <= 1.0)
    total = cp.sum(cp.multiply(2 * ds, cp.inv_pos(e[:-1] + e[1:])))
    problem = cp.Problem(cp.Minimize(total), cons)
    problem.solve(solver=cp.CLARABEL)
    assert problem.status == cp.OPTIMAL, problem.status
    return problem.value


def test_the_path_is_the_points_quintic():
    """HermitePath goes through every point's q, qd, qdd and equals scipy's BPoly."""
    model = DynamicsModel.from_robot_name('panda')
    rng = np.random.default_rng(2)
    t = np.cumsum(rng.uniform(0.05, 0.3, 12))
    traj = Trajectory(model.joint_names, t, rng.normal(size=(12, 7)),
                      rng.normal(size=(12, 7)), rng.normal(size=(12, 7)))
    path, ref = HermitePath(traj), reference_path(traj)
    s = np.linspace(t[0], t[-1], 997)
    for order in range(3):
        assert_allclose(path(s, order), ref.derivative(order)(s) if order else ref(s), 1e-7,
                        f'order {order}')
    assert_allclose(path(t, 1), traj.qd, 1e-9, 'qd at the points')
    assert_allclose(path(t, 2), traj.qdd, 1e-7, 'qdd at the points')


def on_path(traj, retimed, tolerance=1e-3):
    """Assert every retimed position lies within tolerance of the input's path [rad]."""
    path = reference_path(traj)
    dense = path(np.linspace(traj.t[0], traj.t[-1], 20001))
    for q in retimed.q:
        gap = np.min(np.max(np.abs(dense - q), axis=1))
        assert gap <= tolerance, f'{q} is {gap} rad from the path'


def within(model, friction, retimed, limits, vmax, between=25):
    """Assert every retimed point is within the effort and velocity limits (seed's route),
    and so is the quintic joint_trajectory_controller runs between them (scipy's, at
    ``between`` instants of each segment)."""
    for i in range(retimed.points):
        tau = model.compute(retimed.q[i], retimed.qd[i], retimed.qdd[i], friction=friction).tau
        assert (np.abs(tau) <= limits * (1 + 1e-12)).all(), (i, np.abs(tau) / limits)
    assert (np.abs(retimed.qd) <= vmax).all()
    executed = reference_path(retimed)
    fractions = np.arange(1, between + 1) / (between + 1)
    t = (retimed.t[:-1, None] + np.diff(retimed.t)[:, None] * fractions).ravel()
    q, qd, qdd = executed(t), executed.derivative()(t), executed.derivative(2)(t)
    for i in range(t.size):
        tau = model.compute(q[i], qd[i], qdd[i], friction=friction).tau
        assert (np.abs(tau) <= limits).all(), (t[i], np.abs(tau) / limits)
    assert (np.abs(qd) <= vmax).all(), np.max(np.abs(qd) / vmax)


@pytest.mark.filterwarnings("ignore:The problem includes expressions that don't support CPP")
@pytest.mark.parametrize('at_most_planned', [True, False])
def test_against_the_convex_solver(at_most_planned):
    """Coulomb friction only: the duration is within a few % of the convex optimum."""
    model, dynamics = panda(viscous=np.zeros(7))
    traj = planned(model)
    result = time_optimal(dynamics, traj, at_most_planned)
    optimum = convex_duration(traj, dynamics.effort_limits, dynamics.velocity_limits,
                              at_most_planned)
    assert 0.97 * optimum <= result.duration <= 1.05 * optimum, (result.duration, optimum)
    within(model, dynamics.friction, result.trajectory, dynamics.effort_limits,
           dynamics.velocity_limits)
    on_path(traj, result.trajectory)
    assert_allclose(result.efforts, dynamics.split(result.trajectory).efforts(), 1e-9,
                    'efforts handed out')


def test_with_viscous_friction_it_fits_and_beats_the_uniform_stretch():
    """Viscous and smoothed Coulomb friction: within the limits, faster than uniform."""
    model, dynamics = panda(eps=0.2)
    traj = planned(model)
    k = fit.time_scale(dynamics.split(traj), dynamics.effort_limits).k
    assert k > 1.0
    result = time_optimal(dynamics, traj, True)
    within(model, dynamics.friction, result.trajectory, dynamics.effort_limits,
           dynamics.velocity_limits)
    on_path(traj, result.trajectory)
    # The uniform stretch ignores velocity limits: without them the gain is larger.
    assert result.duration < k * traj.duration
    torque_only = time_optimal(dynamics, traj, True, velocity_limits=False)
    assert torque_only.duration < 0.8 * k * traj.duration
    for retimed in (result, torque_only):
        assert retimed.stretch < 1.02


def test_never_faster_than_planned():
    """With no_faster_than_planned, the time between any two input points only grows."""
    model, dynamics = panda()
    traj = planned(model, duration=2.0)
    result = time_optimal(dynamics, traj, True)
    out = result.trajectory
    index = [int(np.argmin(np.max(np.abs(out.q - q), axis=1))) for q in traj.q]
    assert_allclose(out.q[index], traj.q, 1e-12, 'the input points are in the output')
    assert (np.diff(out.t[index]) >= np.diff(traj.t) * (1 - 1e-9)).all()
    assert out.t[0] == traj.t[0]


def test_refusals():
    """One point, or a payload no pose can hold, is a RetimingError."""
    model, dynamics = panda(mass=60.0)
    with pytest.raises(RetimingError, match='two points'):
        time_optimal(dynamics, Trajectory(model.joint_names, [0.0], [PANDA_A], [np.zeros(7)],
                                          [np.zeros(7)]))
    with pytest.raises(RetimingError):
        time_optimal(dynamics, planned(model))


def test_the_planned_timing_does_not_change_a_free_retiming():
    """The same path planned in 0.6 s or in 6 s retimes to the same duration."""
    model, dynamics = panda(eps=0.2)
    fast = time_optimal(dynamics, planned(model, 0.6), False)
    slow = time_optimal(dynamics, planned(model, 6.0), False)
    assert abs(slow.duration - fast.duration) < 1e-3 * fast.duration
    assert slow.duration < 0.3 * 6.0
