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

"""The terms of the seed's equation of motion at one state, only those asked for.

    tau = B(q) qdd + C(q, qd) qd + F_v qd + F_s sign(qd) + g(q) + J(q)^T h_e

:class:`DynamicsTerms` holds every term of one state; :class:`TermPlan` says which of
them to compute; :func:`compute_into` fills the planned ones (and leaves the others as
they were). With every term planned, tau is summed from its parts,
B qdd + C qd + g + F_v qd + F_s sign(qd) + J^T h_e; with fewer, tau comes from one
recursive Newton-Euler pass, rnea(q, qd, qdd) = B qdd + C qd + g (armature included),
plus friction and J^T h_e: the same value to round-off (the tests hold both to 1e-12)
at a fraction of the cost when only tau is wanted.

C(q, qd) is Pinocchio's Coriolis matrix, built from the Christoffel symbols of the first
kind, so that Bdot - 2 C is skew-symmetric.
"""

from typing import Any
from typing import Iterable
from typing import Optional
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray
import pinocchio as pin

from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.frames import Frame
from manip_dynamics.core.friction import Friction
from manip_dynamics.core.wrench import as_wrench
from manip_dynamics.core.wrench import end_effector_jacobian
from manip_dynamics.core.wrench import to_base_axes

if TYPE_CHECKING:
    from manip_dynamics.core.model import DynamicsModel

#: Every term :func:`compute_into` can compute (the attributes of DynamicsTerms
#: besides the echoed state q, qd, qdd and the applied wrench h_e). J^T h_e
#: ('external') is always computed: tau needs it, and it costs nothing without a wrench.
TERM_NAMES = ('B', 'C', 'g', 'coriolis', 'friction', 'external', 'tau', 'kinetic',
              'potential', 'J')


class DynamicsTerms:
    """Every term of the equation of motion at one state, in joint order.

    Attributes:
        q: Joint positions [rad or m].
        qd: Joint velocities [rad/s or m/s].
        qdd: Joint accelerations used for tau [rad/s^2 or m/s^2].
        B: Inertia matrix B(q), n x n, symmetric positive definite [kg·m^2].
        C: Coriolis matrix C(q, qd), n x n (Christoffel symbols) [kg·m^2/s].
        g: Gravity torques g(q) [N·m].
        coriolis: C(q, qd) qd [N·m].
        friction: F_v qd + F_s sign(qd) [N·m].
        external: J(q)^T h_e [N·m].
        tau: The total torque of the seed's equation of motion [N·m].
        kinetic: Kinetic energy T = 1/2 qd^T B qd [J].
        potential: Potential energy U = -sum_i m_i g0^T p_li [J].
        h_e: The applied wrench in base axes [N, N·m] (zeros if none).
        J: End-effector geometric Jacobian in base axes (6 x n, linear rows
            first) when a wrench was applied or J was planned, else None.
    """

    __slots__ = ('q', 'qd', 'qdd', 'B', 'C', 'g', 'coriolis', 'friction', 'external',
                 'tau', 'kinetic', 'potential', 'h_e', 'J')

    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    g: NDArray[np.float64]
    coriolis: NDArray[np.float64]
    friction: NDArray[np.float64]
    external: NDArray[np.float64]
    tau: NDArray[np.float64]
    kinetic: float
    potential: float
    h_e: NDArray[np.float64]
    J: Optional[NDArray[np.float64]]

    def __init__(self, **terms: Any) -> None:
        for name in self.__slots__:
            setattr(self, name, terms.get(name))

    @classmethod
    def empty(cls, n: int) -> 'DynamicsTerms':
        """Return terms with zeroed arrays sized for n joints, to fill with compute_into."""
        return cls(q=np.zeros(n), qd=np.zeros(n), qdd=np.zeros(n), B=np.zeros((n, n)),
                   C=np.zeros((n, n)), g=np.zeros(n), coriolis=np.zeros(n),
                   friction=np.zeros(n), external=np.zeros(n), tau=np.zeros(n),
                   kinetic=0.0, potential=0.0, h_e=np.zeros(6), J=None)

    def __repr__(self) -> str:
        return f'DynamicsTerms(n={len(self.q)}, tau={np.array2string(self.tau, precision=4)})'


class TermPlan:
    """Which terms :func:`compute_into` computes, and by which route.

    Args:
        wanted: Names from :data:`TERM_NAMES`; their prerequisites are added (the
            kinetic energy needs B, C qd needs C).

    Attributes:
        wanted: The terms asked for (a frozenset).
        B, C, g, potential, kinetic, friction, J: Whether each is computed.
        summed: True when tau is summed from B, C and g (all computed anyway); else
            tau, when wanted, comes from one RNEA pass.
    """

    __slots__ = ('wanted', 'B', 'C', 'g', 'potential', 'kinetic', 'friction', 'J', 'tau',
                 'coriolis', 'summed')

    def __init__(self, wanted: Iterable[str]) -> None:
        wanted = frozenset(wanted)
        unknown = wanted - set(TERM_NAMES)
        if unknown:
            raise InvalidParameterError('plan', sorted(unknown),
                                        f'terms must be among {list(TERM_NAMES)}')
        self.wanted = wanted
        self.tau = 'tau' in wanted
        self.kinetic = 'kinetic' in wanted
        self.B = 'B' in wanted or self.kinetic
        self.coriolis = 'coriolis' in wanted
        self.C = 'C' in wanted or self.coriolis
        self.summed = self.tau and self.B and self.C
        self.g = 'g' in wanted or self.summed
        self.coriolis = self.coriolis or self.summed
        self.potential = 'potential' in wanted
        self.friction = 'friction' in wanted or self.tau
        self.J = 'J' in wanted

    def __eq__(self, other: object) -> bool:
        return isinstance(other, TermPlan) and self.wanted == other.wanted

    def __hash__(self) -> int:
        return hash(self.wanted)

    def __repr__(self) -> str:
        return f'TermPlan({sorted(self.wanted)})'


#: Every term of the equation of motion: what :meth:`DynamicsModel.compute` computes
#: (J is then computed only for a wrench, as its J^T h_e needs it).
FULL_PLAN = TermPlan(name for name in TERM_NAMES if name != 'J')


def compute_into(model: 'DynamicsModel', out: DynamicsTerms, q: ArrayLike,
                 qd: Optional[ArrayLike] = None, qdd: Optional[ArrayLike] = None,
                 h_e: Optional[ArrayLike] = None, wrench_frame: Optional[Frame] = None,
                 friction: Optional[Friction] = None, plan: TermPlan = FULL_PLAN) -> DynamicsTerms:
    """Compute the planned terms at (q, qd, qdd, h_e) into ``out``'s arrays.

    Args:
        model: The :class:`~manip_dynamics.core.model.DynamicsModel`.
        out: The :class:`DynamicsTerms` to fill; its arrays are overwritten in place,
            never replaced (they may be views of message buffers). Terms not in
            ``plan`` keep their previous values; q, qd, qdd, h_e are always written.
        q, qd, qdd: Joint positions, velocities (default zeros) and accelerations
            (default zeros), one per joint in ``model.joint_names`` order.
        h_e: Wrench [f; mu] the end effector exerts on the environment, at the
            end-effector frame's origin [N, N·m] (default none).
        wrench_frame: Frame (name or id) whose axes h_e is given in (default: base).
        friction: A :class:`~manip_dynamics.core.friction.Friction` (default none).
        plan: The :class:`TermPlan` (default: every term).

    Returns:
        ``out``.

    Raises:
        DynamicsError: wrong length, NaN/Inf, unknown frame, bad friction size. The
            inputs are checked first: if this raises, ``out`` is unchanged.
    """
    coords = model.coordinates
    q = coords.vector(q, 'q')
    qd_given = qd is not None
    qd = coords.vector(qd, 'qd')
    qdd_given = qdd is not None
    qdd = coords.vector(qdd, 'qdd')
    if friction is not None and friction.n != coords.n:
        raise DimensionError('friction', friction.n, coords.n)
    h = None
    if h_e is not None:
        h = as_wrench(h_e)
        fid = model.wrench_frame_id(wrench_frame)
    pm, data = model.pinocchio_model, model.pinocchio_data
    qp = coords.config(q)
    v = coords.to_model(qd)
    if plan.B:
        out.B[...] = coords.mat_out(pin.crba(pm, data, qp))
    if plan.C:
        out.C[...] = coords.mat_out(pin.computeCoriolisMatrix(pm, data, qp, v))
    if plan.g:
        out.g[...] = coords.vec_out(pin.computeGeneralizedGravity(pm, data, qp))
    if plan.potential:
        out.potential = float(pin.computePotentialEnergy(pm, data, qp))
    J = end_effector_jacobian(model, qp) if plan.J else None
    if h is None:
        out.external.fill(0.0)
        out.h_e.fill(0.0)
    else:
        if J is None:
            J = end_effector_jacobian(model, qp)
        h = to_base_axes(model, h, fid)
        np.matmul(J.T, h, out=out.external)
        out.h_e[:] = h
    out.J = J
    if q is not out.q:
        out.q[:] = q
    if qd is not out.qd:
        out.qd[:] = qd
    if qdd is not out.qdd:
        out.qdd[:] = qdd
    if plan.coriolis:
        out.C.dot(qd, out=out.coriolis)
    if plan.friction:
        if friction is not None:
            friction.torques(qd, out=out.friction)
        else:
            out.friction.fill(0.0)
    if plan.tau:
        tau = out.tau
        if plan.summed:
            # B qdd + C qd + g, summed in this order; a term that is zero by construction
            # (no qdd) is not added, which changes no value.
            if qdd_given:
                out.B.dot(qdd, out=tau)
                tau += out.coriolis
                tau += out.g
            else:
                np.add(out.coriolis, out.g, out=tau)
        else:
            a = coords.to_model(qdd)
            tau[...] = coords.vec_out(pin.rnea(pm, data, qp, v, a))
        if friction is not None and friction.active:
            tau += out.friction
        if h is not None:
            tau += out.external
    if plan.kinetic:
        out.kinetic = 0.5 * float(qd.dot(out.B.dot(qd))) if qd_given else 0.0
    return out
