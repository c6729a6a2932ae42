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

"""The inverse-dynamics residual: the unknown wrench only, with the known one in the model.

The measured torques are those of a robot moving while its end effector exerts a known
wrench (given to the model) and an unknown one; they are built with Pinocchio's RNEA and
the Jacobian directly (not with manip_dynamics), so the residual is checked by a route it
does not use.
"""

import numpy as np
import pinocchio as pin

from checks import assert_allclose
from manip_dynamics import DynamicsModel
from manip_dynamics import Friction
from manip_dynamics.core import estimation
from manip_dynamics.core import wrench_estimate


def test_residual_is_the_unknown_wrench_only():
    """tau_meas - tau(known wrench in the model) = J^T h_unknown, in the seed's sign."""
    model = DynamicsModel.from_robot_name('ur5')
    friction = Friction([0.2] * 6, [0.3] * 6, 0.05)
    rng = np.random.default_rng(21)
    pm = model.pinocchio_model
    data = pm.createData()
    fid = pm.getFrameId(model.end_effector_frame)
    for _ in range(5):
        q, qd, qdd = (rng.uniform(-1, 1, 6) for _ in range(3))
        h_known, h_unknown = rng.uniform(-10, 10, 6), rng.uniform(-10, 10, 6)
        qp = model.configuration(q)
        # Pinocchio's own joint order is the UR5's chain order: the same as joint_names.
        pin.computeJointJacobians(pm, data, qp)
        J = pin.getFrameJacobian(pm, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        tau_meas = (pin.rnea(pm, data, qp, qd, qdd) + friction.torques(qd)
                    + J.T @ (h_known + h_unknown))
        terms = model.compute(q, qd, qdd, h_known, None, friction)
        out = np.empty(6)
        got = estimation.external_torques(tau_meas, terms, out=out)
        assert got is out
        assert_allclose(out, J.T @ h_unknown, 1e-9, 'the unknown wrench alone')
        assert np.abs(J.T @ h_known).max() > 1.0, 'the known wrench would show otherwise'
        result = wrench_estimate.estimate_wrench(J, out)
        assert_allclose(result.wrench, h_unknown, 1e-6, 'and the wrench it comes from')


def test_the_old_least_squares_estimate_is_gone():
    """One home for the wrench estimate: core/wrench_estimate.py."""
    assert not hasattr(estimation, 'estimate_wrench')
