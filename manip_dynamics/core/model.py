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


"""The seed's equation of motion for one state, computed with Pinocchio.

    tau = B(q) qdd + C(q, qd) qd + F_v qd + F_s sign(qd) + g(q) + J(q)^T h_e

:class:`DynamicsModel` owns one reduced Pinocchio model and one Data object;
:meth:`DynamicsModel.compute` returns every term for a state as one
:class:`DynamicsTerms`. Vectors and matrices are in the order of the model's
``joint_names`` (the caller's choice, not the URDF's), one scalar per joint:
a continuous joint's position is its angle [rad], converted internally to
Pinocchio's (cos, sin) pair.

C(q, qd) is Pinocchio's Coriolis matrix, built from the Christoffel symbols
of the first kind, so that Bdot - 2 C is skew-symmetric. A model is not
thread-safe: it reuses one Data object, so use one model per thread.

:meth:`DynamicsModel.compute_into` is the allocation-light form for a loop
(the node's hot path): it writes every term into arrays the caller owns,
e.g. views of preallocated message fields. :meth:`DynamicsModel.compute` is
the same arithmetic into fresh arrays, so both give identical results.
"""

import math

import numpy as np
import pinocchio as pin

from manip_dynamics.core import robot_model
from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.errors import NonFiniteError
from manip_dynamics.core.errors import UnknownFrameError
from manip_dynamics.core.friction import as_coefficients
from manip_dynamics.core.friction import Friction
from manip_dynamics.core.payload import merged_inertia
from manip_dynamics.core.payload import NO_PAYLOAD
from manip_dynamics.core.payload import spatial_inertia
from manip_dynamics.core.payload import validate_payload
from manip_dynamics.core.wrench import as_wrench
from manip_dynamics.core.wrench import rotate_to_base

DEFAULT_GRAVITY = (0.0, 0.0, -9.81)
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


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
            first) when a wrench was applied, else None.
    """

    __slots__ = ('q', 'qd', 'qdd', 'B', 'C', 'g', 'coriolis', 'friction', 'external',
                 'tau', 'kinetic', 'potential', 'h_e', 'J')

    def __init__(self, **terms):
        for name in self.__slots__:
            setattr(self, name, terms.get(name))

    @classmethod
    def empty(cls, n):
        """Return terms with zeroed arrays sized for n joints, to fill with compute_into."""
        return cls(q=np.zeros(n), qd=np.zeros(n), qdd=np.zeros(n), B=np.zeros((n, n)),
                   C=np.zeros((n, n)), g=np.zeros(n), coriolis=np.zeros(n),
                   friction=np.zeros(n), external=np.zeros(n), tau=np.zeros(n),
                   kinetic=0.0, potential=0.0, h_e=np.zeros(6), J=None)

    def __repr__(self):
        return f'DynamicsTerms(n={len(self.q)}, tau={np.array2string(self.tau, precision=4)})'


class DynamicsModel:
    """A fixed-base manipulator model with chosen joints as coordinates.

    Build one with :meth:`from_urdf`, :meth:`from_urdf_file` or
    :meth:`from_robot_name`; they share the keyword arguments of
    :meth:`from_urdf`.
    """

    def __init__(self, urdf, source='robot_description', joints=None,
                 locked_joint_positions=None, gravity=DEFAULT_GRAVITY, armature=None,
                 end_effector_frame=None):
        full = robot_model.build_model(urdf, source)
        chain, tip = robot_model.default_arm_chain(urdf)
        root, _ = robot_model.parse_urdf_tree(urdf)
        if joints is None or len(joints) == 0:
            joints = chain
            if not joints:
                raise InvalidParameterError('joints', [], f'{source} has no movable joint')
        joints = [str(j) for j in joints]
        self._model = robot_model.reduce_model(full, joints, locked_joint_positions)
        self._data = self._model.createData()
        self._joints = tuple(joints)
        self._n = len(joints)
        self.source = source
        self.urdf = urdf
        self._base_frame = root
        self._frames = {f.name: i for i, f in enumerate(self._model.frames)}
        self._ee_frame = self._resolve_frame(end_effector_frame or tip, 'end_effector_frame')
        self._ee_name = self._model.frames[self._ee_frame].name
        self._base_aligned = frozenset(
            i for i, f in enumerate(self._model.frames)
            if f.parentJoint == 0 and np.allclose(f.placement.rotation, np.eye(3)))

        cmap = robot_model.coordinate_map(self._model, joints)
        self._perm = cmap['v_index']
        self._identity = bool(np.array_equal(self._perm, np.arange(self._n)))
        self._cmap = cmap
        self._simple_q = self._identity and self._model.nq == self._n
        self._q_pin = robot_model.pin.neutral(self._model)
        self._zeros = np.zeros(self._n)
        self._zeros.flags.writeable = False
        self._shape = (self._n,)
        # One dot product with ones tells "all finite" for the common case
        # (a NaN or Inf, or an overflowing sum, sends it to the exact check).
        self._ones = np.ones(self._n)
        self._ones.flags.writeable = False
        self._Bqd = np.empty(self._n)
        self._ix = np.ix_(self._perm, self._perm)
        self.gravity = gravity
        self.armature = np.zeros(self._n) if armature is None else armature
        ee = self._model.frames[self._ee_frame]
        self._payload_joint = ee.parentJoint
        self._payload_placement = ee.placement
        self._body_inertia = self._model.inertias[ee.parentJoint].copy()
        self._payload = NO_PAYLOAD

    # -- construction -----------------------------------------------------------------

    @classmethod
    def from_urdf(cls, urdf, **options):
        """Build from URDF text (e.g. a robot_description string).

        Keyword Args:
            joints: Joint names used as coordinates, in output order
                (default: the arm chain, see :mod:`manip_dynamics.core.robot_model`).
            locked_joint_positions: Mapping name -> position for locked joints.
            gravity: Gravity acceleration g0 in base axes [m/s^2].
            armature: Motor/rotor inertia per joint, reflected [kg·m^2].
            end_effector_frame: Frame where h_e acts (default: the chain's tip link).
        """
        return cls(urdf, 'robot_description', **options)

    @classmethod
    def from_urdf_file(cls, path, **options):
        """Build from a URDF file path; see :meth:`from_urdf` for options."""
        return cls(robot_model.urdf_from_file(path), f"urdf file '{path}'", **options)

    @classmethod
    def from_robot_name(cls, name, **options):
        """Build from an example-robot-data robot name (e.g. 'panda', 'ur5')."""
        path = robot_model.urdf_path_from_robot_name(name)
        return cls(robot_model.urdf_from_file(path), f"robot_model '{name}'", **options)

    # -- properties -------------------------------------------------------------------

    @property
    def n(self):
        """Number of joints (generalized coordinates)."""
        return self._n

    @property
    def joint_names(self):
        """Joint names in the order of every vector and matrix row/column."""
        return self._joints

    @property
    def base_frame(self):
        """Name of the base frame Sigma_0 (the URDF root link)."""
        return self._base_frame

    @property
    def end_effector_frame(self):
        """Name of the frame whose origin h_e acts at."""
        return self._ee_name

    @property
    def frame_names(self):
        """Every frame name of the model (links, joints, fixed frames)."""
        return tuple(self._frames)

    @property
    def pinocchio_model(self):
        """The reduced Pinocchio model (joints in tree order, not joint_names order)."""
        return self._model

    @property
    def position_limits(self):
        """(lower, upper) joint position limits [rad or m] in joint order (+-inf if none)."""
        lower = np.empty(self._n)
        upper = np.empty(self._n)
        for i, name in enumerate(self._joints):
            joint = self._model.joints[self._model.getJointId(name)]
            if robot_model.is_continuous(joint):
                lower[i], upper[i] = -np.inf, np.inf
            else:
                lower[i] = self._model.lowerPositionLimit[joint.idx_q]
                upper[i] = self._model.upperPositionLimit[joint.idx_q]
        return lower, upper

    @property
    def gravity(self):
        """Gravity acceleration g0 in base axes [m/s^2] (a copy)."""
        return self._model.gravity.linear.copy()

    @gravity.setter
    def gravity(self, g0):
        g0 = np.array(g0, dtype=float).reshape(-1)
        if g0.size != 3:
            raise DimensionError('gravity', g0.size, 3)
        if not np.isfinite(g0).all():
            raise NonFiniteError('gravity', int(np.flatnonzero(~np.isfinite(g0))[0]))
        self._model.gravity = pin.Motion(g0, np.zeros(3))

    @property
    def armature(self):
        """Reflected motor inertia per joint [kg·m^2], added to B's diagonal (a copy)."""
        return self._model.armature[self._perm].copy()

    @armature.setter
    def armature(self, values):
        values = as_coefficients('armature', values, self._n, self._joints)
        armature = self._model.armature.copy()
        armature[self._perm] = values
        self._model.armature = armature

    def frame_id(self, name, what='frame'):
        """Return the Pinocchio id of a frame name; raise UnknownFrameError if absent."""
        return self._resolve_frame(name, what)

    def _resolve_frame(self, name, what):
        if isinstance(name, (int, np.integer)) and 0 <= name < len(self._model.frames):
            return int(name)
        fid = self._frames.get(name)
        if fid is None:
            raise UnknownFrameError(name, self._frames, what)
        return fid

    # -- state conversion -------------------------------------------------------------

    def _vector(self, x, what):
        if x is None:
            return self._zeros
        x = np.asarray(x, dtype=float)
        if x.shape != self._shape:
            raise DimensionError(f'{what} ({", ".join(self._joints)})',
                                 x.size if x.ndim == 1 else x.shape, self._n)
        if not math.isfinite(x.dot(self._ones)) and not np.isfinite(x).all():
            raise NonFiniteError(what, int(np.flatnonzero(~np.isfinite(x))[0]), self._joints)
        return x

    def configuration(self, q):
        """Return Pinocchio's configuration vector (size nq) for joint positions q."""
        q = self._vector(q, 'q')
        return self._config(q).copy()

    def _config(self, q):
        if self._simple_q:
            return q
        c = self._cmap
        qp = self._q_pin
        qp[c['q_scalar']] = q[c['q_scalar_src']]
        if c['q_angle_src'].size:
            angle = q[c['q_angle_src']]
            qp[c['q_cos']] = np.cos(angle)
            qp[c['q_sin']] = np.sin(angle)
        return qp

    def _to_model(self, x):
        if self._identity:
            return x
        out = np.empty(self._n)
        out[self._perm] = x
        return out

    def _vec_out(self, x):
        return x if self._identity else x[self._perm]

    def _mat_out(self, X):
        return X if self._identity else X[np.ix_(self._perm, self._perm)]

    # -- terms ------------------------------------------------------------------------

    def compute(self, q, qd=None, qdd=None, h_e=None, wrench_frame=None, friction=None):
        """Compute every term of the equation of motion at (q, qd, qdd, h_e).

        Args:
            q: Joint positions [rad or m], one per joint in ``joint_names`` order.
            qd: Joint velocities (default zeros).
            qdd: Joint accelerations (default zeros).
            h_e: Wrench [f; mu] the end-effector exerts on the environment, at
                the end-effector frame's origin [N, N·m] (default none).
            wrench_frame: Frame (name or id) whose axes h_e is expressed in
                (default: the base frame).
            friction: A :class:`Friction` (default: none).

        Returns:
            DynamicsTerms: fresh arrays, safe to keep.

        Raises:
            DynamicsError: wrong length, NaN/Inf, unknown frame, bad friction size.
        """
        return self.compute_into(DynamicsTerms.empty(self._n), q, qd, qdd, h_e, wrench_frame,
                                 friction)

    def compute_into(self, out, q, qd=None, qdd=None, h_e=None, wrench_frame=None,
                     friction=None):
        """Compute every term like :meth:`compute`, writing into ``out``'s arrays.

        Every array of ``out`` (from :meth:`DynamicsTerms.empty`, or views of
        the caller's own float64 buffers of the same shapes, C-contiguous) is
        overwritten in place, and ``kinetic``, ``potential`` and ``J`` are set;
        no array of ``out`` is replaced. The inputs are checked first: if this
        raises, ``out`` is unchanged. Costs no Python loop over joints.

        Args:
            out: The :class:`DynamicsTerms` to fill.
            q, qd, qdd, h_e, wrench_frame, friction: As for :meth:`compute`.

        Returns:
            ``out``.

        Raises:
            DynamicsError: wrong length, NaN/Inf, unknown frame, bad friction size.
        """
        q = self._vector(q, 'q')
        qd_given = qd is not None
        qd = self._vector(qd, 'qd')
        qdd_given = qdd is not None
        qdd = self._vector(qdd, 'qdd')
        if friction is not None and friction.n != self._n:
            raise DimensionError('friction', friction.n, self._n)
        h = None
        if h_e is not None:
            h = as_wrench(h_e)
            fid = self._base_frame_id if wrench_frame is None else \
                self._resolve_frame(wrench_frame, 'wrench frame')
        model, data = self._model, self._data
        qp = self._config(q)
        v = self._to_model(qd)
        B = pin.crba(model, data, qp)
        C = pin.computeCoriolisMatrix(model, data, qp, v)
        g = pin.computeGeneralizedGravity(model, data, qp)
        out.potential = float(pin.computePotentialEnergy(model, data, qp))
        if h is None:
            out.external.fill(0.0)
            out.h_e.fill(0.0)
            out.J = None
        else:
            pin.computeJointJacobians(model, data, qp)
            J = pin.getFrameJacobian(model, data, self._ee_frame, LWA)
            if fid not in self._base_aligned:
                pin.updateFramePlacement(model, data, fid)
                h = rotate_to_base(h, data.oMf[fid].rotation)
            if not self._identity:
                J = J[:, self._perm]
            np.matmul(J.T, h, out=out.external)
            out.h_e[:] = h
            out.J = J
        if self._identity:
            out.B[:] = B
            out.C[:] = C
            out.g[:] = g
        else:
            ix = self._ix
            out.B[:] = B[ix]
            out.C[:] = C[ix]
            out.g[:] = g[self._perm]
        B, C, g = out.B, out.C, out.g
        if q is not out.q:
            out.q[:] = q
        if qd is not out.qd:
            out.qd[:] = qd
        if qdd is not out.qdd:
            out.qdd[:] = qdd
        tau = out.tau
        C.dot(qd, out=out.coriolis)
        if friction is not None:
            friction.torques(qd, out=out.friction)
        else:
            out.friction.fill(0.0)
        # tau = B qdd + C qd + g + friction + J^T h_e, summed in this order; a term
        # that is zero by construction (no qdd, friction or wrench) is not added, which
        # changes no value.
        if qdd_given:
            B.dot(qdd, out=tau)
            tau += out.coriolis
            tau += g
        else:
            np.add(out.coriolis, g, out=tau)
        if friction is not None and friction.active:
            tau += out.friction
        if h is not None:
            tau += out.external
        if qd_given:
            Bqd = B.dot(qd, out=self._Bqd)
            out.kinetic = 0.5 * float(qd.dot(Bqd))
        else:
            out.kinetic = 0.0
        return out

    @property
    def _base_frame_id(self):
        return self._frames[self._base_frame]

    def inertia(self, q):
        """Return B(q) [kg·m^2] in joint order."""
        qp = self._config(self._vector(q, 'q'))
        return self._mat_out(pin.crba(self._model, self._data, qp))

    def coriolis_matrix(self, q, qd):
        """Return C(q, qd) (Christoffel symbols of the first kind) in joint order."""
        qp = self._config(self._vector(q, 'q'))
        v = self._to_model(self._vector(qd, 'qd'))
        return self._mat_out(pin.computeCoriolisMatrix(self._model, self._data, qp, v))

    def gravity_torques(self, q):
        """Return g(q) [N·m] in joint order."""
        qp = self._config(self._vector(q, 'q'))
        return self._vec_out(pin.computeGeneralizedGravity(self._model, self._data, qp))

    def potential_energy(self, q):
        """Return U(q) = -sum_i m_i g0^T p_li [J]."""
        qp = self._config(self._vector(q, 'q'))
        return float(pin.computePotentialEnergy(self._model, self._data, qp))

    def jacobian(self, q, frame=None):
        """Return the geometric Jacobian [J_P; J_O] of a frame in base axes (6 x n).

        Args:
            q: Joint positions.
            frame: Frame name or id (default: the end-effector frame).
        """
        fid = self._ee_frame if frame is None else self._resolve_frame(frame, 'frame')
        qp = self._config(self._vector(q, 'q'))
        J = pin.computeFrameJacobian(self._model, self._data, qp, fid, LWA)
        return J if self._identity else J[:, self._perm]

    def frame_placement(self, q, frame):
        """Return (R, p): orientation and origin of a frame in the base frame at q."""
        fid = self._resolve_frame(frame, 'frame')
        qp = self._config(self._vector(q, 'q'))
        pin.framesForwardKinematics(self._model, self._data, qp)
        placement = self._data.oMf[fid]
        return placement.rotation.copy(), placement.translation.copy()

    # -- beyond the seed: payload, forward dynamics, task space -------------------------

    @property
    def payload(self):
        """The attached payload: (mass [kg], com [m], inertia [kg·m^2]), zeros if none.

        A :class:`~manip_dynamics.core.payload.Payload`; com and inertia in the
        end-effector frame, inertia as (ixx, ixy, ixz, iyy, iyz, izz) about the CoM.
        """
        return self._payload

    def set_payload(self, mass, com=(0.0, 0.0, 0.0), inertia=(0.0,) * 6):
        """Attach a payload to the end-effector body, replacing any previous one.

        The payload's CoM and inertia are given in the end-effector frame (see
        :mod:`manip_dynamics.core.payload`); every term changes as if the URDF had the
        payload welded to the end-effector link. Mass 0 removes it, whatever com and
        inertia hold; mass > 0 with a zero inertia is a point mass.

        Raises:
            DynamicsError: a non-physical payload (the model is then unchanged).
        """
        payload = validate_payload(mass, com, inertia)
        merged = merged_inertia(self._body_inertia, self._payload_placement,
                                spatial_inertia(payload))
        self._model.inertias[self._payload_joint] = merged
        self._payload = payload

    def forward_dynamics(self, q, qd, tau, h_e=None, wrench_frame=None, friction=None):
        """Return qdd = B^-1 (tau - C qd - F_v qd - F_s sign(qd) - g - J^T h_e), by ABA.

        Pinocchio's articulated-body algorithm gives the joint accelerations the
        torques ``tau`` [N·m] produce at (q, qd) without forming or inverting B.

        Args:
            q, qd: Joint positions and velocities.
            tau: Joint torques applied by the actuators [N·m] (e.g. measured efforts).
            h_e, wrench_frame, friction: As for :meth:`compute`.
        """
        q = self._vector(q, 'q')
        qd = self._vector(qd, 'qd')
        net = np.array(self._vector(tau, 'tau'), dtype=float)
        if friction is not None:
            net -= friction.torques(qd)
        if h_e is not None:
            h = as_wrench(h_e)
            fid = self._base_frame_id if wrench_frame is None else \
                self._resolve_frame(wrench_frame, 'wrench frame')
            qp = self._config(q)
            pin.computeJointJacobians(self._model, self._data, qp)
            J = pin.getFrameJacobian(self._model, self._data, self._ee_frame, LWA)
            if fid not in self._base_aligned:
                pin.updateFramePlacement(self._model, self._data, fid)
                h = rotate_to_base(h, self._data.oMf[fid].rotation)
            net -= self._vec_out(J.T @ h)
        qp = self._config(q)
        qdd = pin.aba(self._model, self._data, qp, self._to_model(qd), self._to_model(net))
        return self._vec_out(np.asarray(qdd)).copy()

    def task_space_inertia(self, q, B=None, J=None, rcond=1e-6):
        """Return the operational-space inertia Lambda = (J B^-1 J^T)^-1, or None.

        Args:
            q: Joint positions.
            B: B(q) if already computed (joint order).
            J: The end-effector Jacobian in base axes if already computed.
            rcond: J must have 6 singular values above rcond times the largest;
                otherwise (fewer than 6 joints, or a singularity) None is returned.

        Returns:
            6 x 6 symmetric matrix [kg, kg·m, kg·m^2] in base axes (linear first), or None.
        """
        if J is None:
            J = self.jacobian(q)
        if B is None:
            B = self.inertia(q)
        if J.shape[1] < 6:
            return None
        sigma = np.linalg.svd(J, compute_uv=False)
        if sigma[-1] <= rcond * sigma[0]:
            return None
        X = np.linalg.solve(B, J.T)
        Lambda = np.linalg.inv(J @ X)
        return 0.5 * (Lambda + Lambda.T)

    def estimate_external(self, q, qd, qdd, tau_measured, friction=None):
        """Estimate the external joint torques and the end-effector wrench.

        tau_ext = tau_measured - (B qdd + C qd + F_v qd + F_s sign(qd) + g), and
        h_e = (J^T)^+ tau_ext: the wrench the end effector exerts on the
        environment at its origin, in base axes (the sign convention of h_e).

        Returns:
            (tau_ext [N·m], h_e [N, N·m] or None when J^T has no full column rank).
        """
        terms = self.compute(q, qd, qdd, friction=friction)
        tau_ext = self._vector(tau_measured, 'tau_measured') - terms.tau
        J = self.jacobian(q)
        if np.linalg.matrix_rank(J.T) < min(6, self._n):
            return tau_ext, None
        h, *_ = np.linalg.lstsq(J.T, tau_ext, rcond=None)
        return tau_ext, h

    def default_friction(self):
        """Return friction-free coefficients sized for this model."""
        return Friction.zero(self._n)
