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

"""One loaded manipulator: :class:`DynamicsModel`, and the seed's terms for a state.

    tau = B(q) qdd + C(q, qd) qd + F_v qd + F_s sign(qd) + g(q) + J(q)^T h_e

:class:`DynamicsModel` owns one reduced Pinocchio model and one Data object (a
workspace sized once for that model); :meth:`DynamicsModel.compute` returns every term
for a state as one :class:`~manip_dynamics.core.terms.DynamicsTerms`, and
:meth:`DynamicsModel.compute_into` writes the terms a
:class:`~manip_dynamics.core.terms.TermPlan` asks for into arrays the caller owns (the
node's hot path). Vectors and matrices are in the order of the model's ``joint_names``
(the caller's choice, not the URDF's), one scalar per joint: a continuous joint's
position is its angle [rad] (see :mod:`manip_dynamics.core.coordinates`).

A model is not thread-safe: it reuses one Data object, so use one model per thread.
"""

import os
import types
from typing import Mapping
from typing import Optional
from typing import Sequence
from typing import TypedDict
from typing import Union
from typing import Unpack

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray
import pinocchio as pin

from manip_dynamics.core import estimation
from manip_dynamics.core import robot_model
from manip_dynamics.core import terms as terms_module
from manip_dynamics.core.coordinates import JointCoordinates
from manip_dynamics.core.coordinates import position_limits
from manip_dynamics.core.frames import Frame
from manip_dynamics.core.frames import FrameIndex
from manip_dynamics.core.friction import as_coefficients
from manip_dynamics.core.friction import Friction
from manip_dynamics.core.payload import Payload
from manip_dynamics.core.payload import PayloadMount
from manip_dynamics.core.terms import DynamicsTerms
from manip_dynamics.core.terms import FULL_PLAN
from manip_dynamics.core.terms import TermPlan
from manip_dynamics.core.values import finite_vector
from manip_dynamics.core.wrench import LWA

__all__ = ['DEFAULT_GRAVITY', 'DynamicsModel', 'DynamicsTerms', 'ModelOptions', 'TermPlan',
           'as_gravity']

DEFAULT_GRAVITY = (0.0, 0.0, -9.81)


class ModelOptions(TypedDict, total=False):
    """The keyword arguments the factories share (see :meth:`DynamicsModel.from_urdf`)."""

    joints: Optional[Sequence[str]]
    locked_joint_positions: Optional[Mapping[str, float]]
    gravity: ArrayLike
    armature: Optional[ArrayLike]
    end_effector_frame: Optional[Frame]


def as_gravity(g0: ArrayLike, what: str = 'gravity') -> NDArray[np.float64]:
    """Check a gravity vector g0 [m/s^2] in base axes and return it as a float array.

    Raises:
        DimensionError: not 3 values.
        NonFiniteError: a NaN or Inf entry.
    """
    return finite_vector(what, g0, 3, '[m/s^2]')


class DynamicsModel:
    """A fixed-base manipulator model with chosen joints as coordinates.

    Build one with :meth:`from_urdf`, :meth:`from_urdf_file` or
    :meth:`from_robot_name`; they share the keyword arguments of
    :meth:`from_urdf`.
    """

    def __init__(self, urdf: str, source: str = 'robot_description',
                 joints: Optional[Sequence[str]] = None,
                 locked_joint_positions: Optional[Mapping[str, float]] = None,
                 gravity: ArrayLike = DEFAULT_GRAVITY, armature: Optional[ArrayLike] = None,
                 end_effector_frame: Optional[Frame] = None) -> None:
        robot = robot_model.load_robot(urdf, source, joints, locked_joint_positions,
                                       end_effector_frame, armature)
        joints = robot.joints
        self._model = robot.model
        self._data = robot.data
        self._joints = joints
        self._n = len(joints)
        self.source = source
        self.urdf = urdf
        self._base_frame = robot.base_frame
        self.frames = FrameIndex(self._model, robot.base_frame)
        self._ee_frame = robot.end_effector_frame_id
        self._ee_name = robot.end_effector_frame
        self._locked = types.MappingProxyType(dict(robot.locked_joint_positions))
        self.coordinates = JointCoordinates(self._model, joints)
        self.gravity = gravity
        self._mount = PayloadMount(self._model, self._ee_frame)

    # -- construction -----------------------------------------------------------------

    @classmethod
    def from_urdf(cls, urdf: str, **options: Unpack[ModelOptions]) -> 'DynamicsModel':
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
    def from_urdf_file(cls, path: Union[str, 'os.PathLike[str]'],
                       **options: Unpack[ModelOptions]) -> 'DynamicsModel':
        """Build from a URDF file path; see :meth:`from_urdf` for options."""
        return cls(robot_model.urdf_from_file(path), f"urdf file '{path}'", **options)

    @classmethod
    def from_robot_name(cls, name: str, **options: Unpack[ModelOptions]) -> 'DynamicsModel':
        """Build from an example-robot-data robot name (e.g. 'panda', 'ur5')."""
        path = robot_model.urdf_path_from_robot_name(name)
        return cls(robot_model.urdf_from_file(path), f"robot_model '{name}'", **options)

    # -- properties -------------------------------------------------------------------

    @property
    def n(self) -> int:
        """Number of joints (generalized coordinates)."""
        return self._n

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in the order of every vector and matrix row/column."""
        return self._joints

    @property
    def base_frame(self) -> str:
        """Name of the base frame Sigma_0 (the URDF root link)."""
        return self._base_frame

    @property
    def end_effector_frame(self) -> str:
        """Name of the frame whose origin h_e acts at."""
        return self._ee_name

    @property
    def locked_joint_positions(self) -> Mapping[str, float]:
        """Position [rad or m] of every locked joint (mimic joints included), by name."""
        return self._locked

    @property
    def end_effector_frame_id(self) -> int:
        """Pinocchio id of :attr:`end_effector_frame`."""
        return self._ee_frame

    @property
    def joints_not_moving_end_effector(self) -> tuple[str, ...]:
        """The joints (in joint order) on no path from the base to the end effector.

        Their Jacobian columns are zero at every q: a wrench or payload at the end
        effector loads none of them, and the estimated wrench sees nothing of theirs.
        Empty for one chain; for joints on several branches (two arms) the joints
        off the end effector's branch.
        """
        pm = self._model
        supports = set(pm.supports[pm.frames[self._ee_frame].parentJoint])
        return tuple(name for name in self._joints if pm.getJointId(name) not in supports)

    @property
    def base_aligned_frames(self) -> frozenset[int]:
        """Ids of the frames fixed to the base with the base's orientation."""
        return self.frames.base_aligned

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Every frame name of the model (links, joints, fixed frames)."""
        return self.frames.names

    @property
    def pinocchio_model(self) -> pin.Model:
        """The reduced Pinocchio model (joints in tree order, not joint_names order)."""
        return self._model

    @property
    def pinocchio_data(self) -> pin.Data:
        """The Data workspace of :attr:`pinocchio_model` that every computation reuses."""
        return self._data

    @property
    def position_limits(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(lower, upper) joint position limits [rad or m] in joint order (+-inf if none)."""
        return position_limits(self._model, self._joints)

    @property
    def gravity(self) -> NDArray[np.float64]:
        """Gravity acceleration g0 in base axes [m/s^2] (a copy)."""
        return self._model.gravity.linear.copy()

    @gravity.setter
    def gravity(self, g0: ArrayLike) -> None:
        self._model.gravity = pin.Motion(as_gravity(g0), np.zeros(3))

    @property
    def armature(self) -> NDArray[np.float64]:
        """Reflected motor inertia per joint [kg·m^2], added to B's diagonal (a copy)."""
        return self._model.armature[self.coordinates.perm].copy()

    @armature.setter
    def armature(self, values: ArrayLike) -> None:
        values = as_coefficients('armature', values, self._n, self._joints)
        armature = self._model.armature.copy()
        armature[self.coordinates.perm] = values
        self._model.armature = armature

    def frame_id(self, name: Frame, what: str = 'frame') -> int:
        """Return the Pinocchio id of a frame name; raise UnknownFrameError if absent."""
        return self.frames.id(name, what)

    def wrench_frame_id(self, frame: Optional[Frame] = None) -> int:
        """Return the id of the frame a wrench's axes are given in (None: the base)."""
        return self.frames.wrench_frame(frame)

    def configuration(self, q: ArrayLike) -> NDArray[np.float64]:
        """Return Pinocchio's configuration vector (size nq) for joint positions q."""
        coords = self.coordinates
        return coords.config(coords.vector(q, 'q')).copy()

    # -- terms ------------------------------------------------------------------------

    def compute(self, q: ArrayLike, qd: Optional[ArrayLike] = None,
                qdd: Optional[ArrayLike] = None, h_e: Optional[ArrayLike] = None,
                wrench_frame: Optional[Frame] = None,
                friction: Optional[Friction] = None) -> DynamicsTerms:
        """Compute every term of the equation of motion at (q, qd, qdd, h_e).

        Args:
            q: Joint positions [rad or m], one per joint in ``joint_names`` order.
            qd: Joint velocities (default zeros).
            qdd: Joint accelerations (default zeros).
            h_e: Wrench [f; mu] the end-effector exerts on the environment, at
                the end-effector frame's origin [N, N·m] (default none).
            wrench_frame: Frame (name or id) whose axes h_e is expressed in
                (default: the base frame).
            friction: A :class:`~manip_dynamics.core.friction.Friction` (default: none).

        Returns:
            DynamicsTerms: fresh arrays, safe to keep.

        Raises:
            DynamicsError: wrong length, NaN/Inf, unknown frame, bad friction size.
        """
        return self.compute_into(DynamicsTerms.empty(self._n), q, qd, qdd, h_e, wrench_frame,
                                 friction)

    def compute_into(self, out: DynamicsTerms, q: ArrayLike, qd: Optional[ArrayLike] = None,
                     qdd: Optional[ArrayLike] = None, h_e: Optional[ArrayLike] = None,
                     wrench_frame: Optional[Frame] = None,
                     friction: Optional[Friction] = None,
                     plan: TermPlan = FULL_PLAN) -> DynamicsTerms:
        """Compute the terms of ``plan`` (default all) like :meth:`compute`, into ``out``.

        See :func:`manip_dynamics.core.terms.compute_into`: ``out``'s arrays (from
        :meth:`DynamicsTerms.empty`, or views of the caller's own C-contiguous float64
        buffers of the same shapes) are overwritten in place, never replaced; terms not
        in the plan keep their values. With the full plan the result equals
        :meth:`compute` bit for bit. Costs no Python loop over joints.
        """
        return terms_module.compute_into(self, out, q, qd, qdd, h_e, wrench_frame, friction,
                                         plan)

    def inertia(self, q: ArrayLike) -> NDArray[np.float64]:
        """Return B(q) [kg·m^2] in joint order."""
        coords = self.coordinates
        qp = coords.config(coords.vector(q, 'q'))
        return coords.mat_out(pin.crba(self._model, self._data, qp))

    def coriolis_matrix(self, q: ArrayLike, qd: ArrayLike) -> NDArray[np.float64]:
        """Return C(q, qd) (Christoffel symbols of the first kind) in joint order."""
        coords = self.coordinates
        qp = coords.config(coords.vector(q, 'q'))
        v = coords.to_model(coords.vector(qd, 'qd'))
        return coords.mat_out(pin.computeCoriolisMatrix(self._model, self._data, qp, v))

    def gravity_torques(self, q: ArrayLike) -> NDArray[np.float64]:
        """Return g(q) [N·m] in joint order."""
        coords = self.coordinates
        qp = coords.config(coords.vector(q, 'q'))
        return coords.vec_out(pin.computeGeneralizedGravity(self._model, self._data, qp))

    def potential_energy(self, q: ArrayLike) -> float:
        """Return U(q) = -sum_i m_i g0^T p_li [J]."""
        coords = self.coordinates
        qp = coords.config(coords.vector(q, 'q'))
        return float(pin.computePotentialEnergy(self._model, self._data, qp))

    def jacobian(self, q: ArrayLike, frame: Optional[Frame] = None) -> NDArray[np.float64]:
        """Return the geometric Jacobian [J_P; J_O] of a frame in base axes (6 x n).

        Args:
            q: Joint positions.
            frame: Frame name or id (default: the end-effector frame).
        """
        fid = self._ee_frame if frame is None else self.frames.id(frame)
        coords = self.coordinates
        qp = coords.config(coords.vector(q, 'q'))
        J = pin.computeFrameJacobian(self._model, self._data, qp, fid, LWA)
        return coords.cols_out(J)

    def frame_placement(self, q: ArrayLike,
                        frame: Frame) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return (R, p): orientation and origin of a frame in the base frame at q."""
        fid = self.frames.id(frame)
        coords = self.coordinates
        qp = coords.config(coords.vector(q, 'q'))
        pin.framesForwardKinematics(self._model, self._data, qp)
        placement = self._data.oMf[fid]
        return placement.rotation.copy(), placement.translation.copy()

    # -- payload, forward dynamics, task space ------------------------------------------

    @property
    def payload(self) -> Payload:
        """The attached payload: (mass [kg], com [m], inertia [kg·m^2]), zeros if none.

        A :class:`~manip_dynamics.core.payload.Payload`; com and inertia in the
        end-effector frame, inertia as (ixx, ixy, ixz, iyy, iyz, izz) about the CoM.
        """
        return self._mount.payload

    def set_payload(self, mass: float, com: ArrayLike = (0.0, 0.0, 0.0),
                    inertia: ArrayLike = (0.0,) * 6) -> None:
        """Attach a payload to the end-effector body, replacing any previous one.

        The payload's CoM and inertia are given in the end-effector frame (see
        :mod:`manip_dynamics.core.payload`); every term changes as if the URDF had the
        payload welded to the end-effector link. Mass 0 removes it, whatever com and
        inertia hold; mass > 0 with a zero inertia is a point mass.

        Raises:
            DynamicsError: a non-physical payload (the model is then unchanged).
        """
        self._mount.attach(mass, com, inertia)

    def forward_dynamics(self, q: ArrayLike, qd: Optional[ArrayLike], tau: ArrayLike,
                         h_e: Optional[ArrayLike] = None, wrench_frame: Optional[Frame] = None,
                         friction: Optional[Friction] = None) -> NDArray[np.float64]:
        """Return qdd by ABA; see :func:`manip_dynamics.core.estimation.forward_dynamics`."""
        return estimation.forward_dynamics(self, q, qd, tau, h_e, wrench_frame, friction)

    def task_space_inertia(self, q: ArrayLike, B: Optional[NDArray[np.float64]] = None,
                           J: Optional[NDArray[np.float64]] = None,
                           rcond: float = 1e-6) -> Optional[NDArray[np.float64]]:
        """Return Lambda; see :func:`manip_dynamics.core.estimation.task_space_inertia`."""
        return estimation.task_space_inertia(self, q, B, J, rcond)
