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


"""Loading a serial manipulator into a Pinocchio model with chosen coordinates.

A model comes from a URDF string (what a ``robot_description`` parameter or
topic carries), a URDF file, or an example-robot-data robot name. The caller
chooses which 1-DoF joints are the generalized coordinates; every other
joint is locked at a given position (default: its neutral position) by
building Pinocchio's reduced model. The base is always fixed: the URDF root
link is the base frame Sigma_0 of the seed. :func:`load_robot` does it all
and returns a :class:`LoadedRobot`.

When no joints are chosen, the default is the robot's *arm chain*: walking
the URDF link tree from the root, the movable joints along the single branch
that holds movable joints, stopping before the first link whose children
hold more than one movable subtree (a gripper's fingers) or that ends the
chain (``panda_hand`` for the Panda, ``wrist_3_link`` for the UR5). A robot
whose tree branches into arms, a head or wheels (TIAGo, Baxter: a branch
below the stop branches again) has no default: the error lists its serial
chains to choose ``joints`` from, since any pick would be a guess.

The default end effector is the tip of the chain that holds the chosen
joints: the same walk, from the deepest chosen joint (locked joints on the
way are passed): ``hand_palm_link`` for TIAGo's arm, ``left_gripper_base_link``
for Baxter's left arm. Joints on several branches (both of Baxter's arms)
default to the tip of the branch of the last deepest joint listed. A frame
that no chosen joint moves (its Jacobian is zero) is refused as end effector.

What is refused at load, and what is served:

* Malformed URDFs: see :mod:`manip_dynamics.core.urdf_tree` (negative or
  non-finite masses, zero-length axes, non-finite numbers, undeclared links).
* Massless links are accepted. A chosen joint that moves no inertia (every
  link below it massless, a prismatic joint moving no mass, a point mass on
  its axis) without armature makes B(q) singular at every q: refused as
  :class:`~manip_dynamics.core.errors.SingularInertiaError` naming the joint
  and its massless links. B singular at some states only is served; callers
  test :func:`manip_dynamics.core.checks.is_positive_definite` per state.
* Mimic joints (q = multiplier * q_master + offset) whose master is locked
  are locked where the relation puts them (the Panda's second finger follows
  the first). A mimic joint whose master is a chosen coordinate is refused
  (:class:`~manip_dynamics.core.errors.MimicJointError`): following a moving
  master would need the projected terms S^T B S, S^T C S, ..., and Pinocchio
  4.1's own mimic joints give a wrong C (computeCoriolisMatrix) and raise in
  ABA and the energies. A mimic joint is never a coordinate itself.
* Size limits, checked before Pinocchio allocates: :data:`MAX_URDF_BYTES`,
  :data:`MAX_JOINTS` and :data:`MAX_COORDINATES`.
"""

import math
import os
from typing import Any
from typing import Mapping
from typing import Optional
from typing import Sequence
from typing import Union

import numpy as np
from numpy.typing import ArrayLike
import pinocchio as pin

from manip_dynamics.core import structure
from manip_dynamics.core.coordinates import coordinate_map
from manip_dynamics.core.coordinates import is_continuous
from manip_dynamics.core.coordinates import is_coordinate_joint
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.errors import ModelLoadError
from manip_dynamics.core.errors import ModelTooLargeError
from manip_dynamics.core.errors import UnknownJointError
from manip_dynamics.core.errors import UnsupportedJointError
from manip_dynamics.core.frames import Frame
from manip_dynamics.core.friction import as_coefficients
from manip_dynamics.core.urdf_tree import parse_urdf_tree
from manip_dynamics.core.urdf_tree import UrdfTree

MAX_URDF_BYTES = 10_000_000
"""Largest URDF text accepted [bytes] (UTF-8): 50 times example-robot-data's largest
(tiago_dual, 0.21 MB)."""

MAX_JOINTS = 1000
"""Most <joint> elements (of any type) a URDF may have: 8 times example-robot-data's
largest (tiago_dual, 129). Pinocchio's parser recurses along the tree, so a deep enough
chain overflows the stack and ends the process; the limit stays well below that depth."""

MAX_COORDINATES = 128
"""Most chosen joints (generalized coordinates n). Pinocchio's Data grows as n^3, so
the limit is checked before it is created."""


class LoadedRobot:
    """What :func:`load_robot` returns: the reduced model and the names around it.

    Attributes:
        model: The reduced Pinocchio model (chosen joints only, tree order).
        data: A Data object of ``model``, already created.
        joints: Chosen joint names, in the caller's order (tuple).
        base_frame: The URDF root link (Sigma_0).
        end_effector_frame: Name of the frame where h_e acts.
        end_effector_frame_id: Its Pinocchio frame id in ``model``.
        locked_joint_positions: Every locked joint -> its position [rad or m],
            mimic joints included (neutral ones too).
    """

    __slots__ = ('model', 'data', 'joints', 'base_frame', 'end_effector_frame',
                 'end_effector_frame_id', 'locked_joint_positions')

    model: pin.Model
    data: pin.Data
    joints: tuple[str, ...]
    base_frame: str
    end_effector_frame: str
    end_effector_frame_id: int
    locked_joint_positions: dict[str, float]

    def __init__(self, **fields: Any) -> None:
        for name in self.__slots__:
            setattr(self, name, fields[name])


def urdf_from_file(path: Union[str, 'os.PathLike[str]']) -> str:
    """Read a URDF file and return its text.

    Args:
        path: Path of the URDF file.

    Raises:
        ModelLoadError: the file does not exist, is a directory, or cannot be read.
        ModelTooLargeError: the file is larger than :data:`MAX_URDF_BYTES` (not read).
    """
    path = os.fspath(path)
    source = f"urdf file '{path}'"
    if os.path.isdir(path):
        raise ModelLoadError(source, 'is a directory, not a URDF file')
    if not os.path.isfile(path):
        raise ModelLoadError(source, 'no such file')
    try:
        size = os.path.getsize(path)
        if size > MAX_URDF_BYTES:
            raise ModelTooLargeError(source, 'bytes of URDF text', size, MAX_URDF_BYTES,
                                     'MAX_URDF_BYTES')
        with open(path, encoding='utf-8') as stream:
            return stream.read()
    except (OSError, UnicodeDecodeError) as err:
        raise ModelLoadError(source, str(err)) from err


def example_robot_names() -> list[str]:
    """Return the robot names example-robot-data can load from a URDF."""
    import example_robot_data

    loaders = example_robot_data.robots_loader.ROBOTS
    return sorted(name for name, loader in loaders.items() if loader.urdf_filename)


def urdf_path_from_robot_name(name: str) -> str:
    """Return the URDF path of an example-robot-data robot, without building it.

    Raises:
        ModelLoadError: the name is unknown, or the robot is described by SDF only.
    """
    try:
        import example_robot_data
    except ImportError as err:  # pragma: no cover - dependency missing
        raise ModelLoadError(f"robot_model '{name}'",
                             'example-robot-data is not installed') from err
    loaders = example_robot_data.robots_loader.ROBOTS
    loader = loaders.get(name)
    if loader is None or not loader.urdf_filename:
        raise ModelLoadError(
            f"robot_model '{name}'",
            'unknown example-robot-data robot; known: ' + ', '.join(example_robot_names()))
    relative = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    base = loader.model_path or example_robot_data.robots_loader.getModelPath(relative)
    return os.path.join(base, relative)


def check_urdf_text(urdf: str, source: str = 'robot_description') -> None:
    """Refuse an empty URDF, or one over :data:`MAX_URDF_BYTES`, before parsing it.

    Raises:
        ModelLoadError, ModelTooLargeError.
    """
    if not isinstance(urdf, str) or not urdf.strip():
        raise ModelLoadError(source, 'empty URDF')
    # A character is 1 to 4 bytes: count the bytes only when it can matter.
    if len(urdf) * 4 > MAX_URDF_BYTES:
        size = len(urdf.encode('utf-8', 'surrogatepass'))
        if size > MAX_URDF_BYTES:
            raise ModelTooLargeError(source, 'bytes of URDF text', size, MAX_URDF_BYTES,
                                     'MAX_URDF_BYTES')


def default_arm_chain(urdf: str, source: str = 'robot_description') -> tuple[list[str], str]:
    """Return (arm joint names, end-effector link) by the rule in the module doc.

    The joint list is empty when the robot has no movable joint or no
    unambiguous arm (see :func:`load_robot` for the error that lists chains).
    """
    check_urdf_text(urdf, source)
    return parse_urdf_tree(urdf, source, MAX_JOINTS).arm_chain()


def build_model(urdf: str, source: str = 'robot_description') -> pin.Model:
    """Build a fixed-base Pinocchio model from URDF text, after the checks of urdf_tree.

    Raises:
        ModelLoadError: the URDF does not parse or fails a check.
    """
    check_urdf_text(urdf, source)
    return _build(parse_urdf_tree(urdf, source, MAX_JOINTS).model_xml(), source)


def _build(urdf: str, source: str) -> pin.Model:
    try:
        return pin.buildModelFromXML(urdf)
    except (RuntimeError, ValueError) as err:
        raise ModelLoadError(source, f'Pinocchio rejected the URDF: {err}') from err


def check_joints(model: pin.Model, joints: Sequence[str]) -> None:
    """Refuse an empty or repeating joint list, unknown names and multi-DoF joints.

    Raises:
        UnknownJointError, UnsupportedJointError, InvalidParameterError.
    """
    names = list(model.names)[1:]
    coordinate_names = [n for n in names if is_coordinate_joint(model.joints[model.getJointId(n)])]
    if len(set(joints)) != len(joints):
        dup = sorted({n for n in joints if list(joints).count(n) > 1})
        raise InvalidParameterError('joints', list(joints), f'names must be unique ({dup} repeat)')
    if not joints:
        raise InvalidParameterError('joints', list(joints), 'at least one joint is needed')
    for name in joints:
        if name not in names:
            raise UnknownJointError(name, coordinate_names, 'joints')
        joint = model.joints[model.getJointId(name)]
        if not is_coordinate_joint(joint):
            raise UnsupportedJointError(name, joint.shortname())


def locked_positions(model: pin.Model, joints: Sequence[str],
                     locked_joint_positions: Optional[Mapping[str, float]] = None,
                     tree: Optional[UrdfTree] = None) -> dict[str, float]:
    """Return the position of every joint that is not in ``joints`` [rad or m].

    Args:
        model: Full fixed-base Pinocchio model.
        joints: Names of the joints kept as generalized coordinates.
        locked_joint_positions: Optional mapping joint name -> position; others
            lock at 0 (their neutral position), mimic joints where their master puts them.
        tree: The :class:`~manip_dynamics.core.urdf_tree.UrdfTree`, for mimic joints.

    Raises:
        UnknownJointError, UnsupportedJointError, InvalidParameterError, MimicJointError.
    """
    names = list(model.names)[1:]
    given: dict[str, float] = {}
    for name, value in dict(locked_joint_positions or {}).items():
        if name not in names:
            raise UnknownJointError(name, [n for n in names if n not in joints],
                                    'locked_joint_positions')
        if name in joints:
            raise InvalidParameterError(f'locked_joint_positions.{name}', value,
                                        'a joint listed in joints cannot also be locked')
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = math.nan
        if not math.isfinite(number):
            raise InvalidParameterError(f'locked_joint_positions.{name}', value,
                                        'must be a finite number [rad or m]')
        joint = model.joints[model.getJointId(name)]
        if not is_coordinate_joint(joint):
            raise UnsupportedJointError(name, joint.shortname())
        given[name] = number
    positions = {n: given.get(n, 0.0) for n in names
                 if n not in joints and is_coordinate_joint(model.joints[model.getJointId(n)])}
    if tree is not None:
        positions.update(structure.mimic_positions(tree, joints, positions, given))
    return positions


def reduce_model(model: pin.Model, joints: Sequence[str],
                 locked_joint_positions: Optional[Mapping[str, float]] = None,
                 tree: Optional[UrdfTree] = None) -> pin.Model:
    """Lock every joint not in ``joints`` and return the reduced model.

    Args:
        model: Full fixed-base Pinocchio model.
        joints: Names of the joints kept as generalized coordinates.
        locked_joint_positions: Optional mapping joint name -> position
            [rad or m] for locked joints; others lock at their neutral position.
        tree: The URDF tree; with it, mimic joints follow their locked master.

    Returns:
        The reduced Pinocchio model (its joints in tree order).

    Raises:
        UnknownJointError, UnsupportedJointError, InvalidParameterError, MimicJointError.
    """
    check_joints(model, joints)
    return _reduce(model, joints, locked_positions(model, joints, locked_joint_positions, tree))


def _reduce(model: pin.Model, joints: Sequence[str], positions: Mapping[str, float]) -> pin.Model:
    q_ref = pin.neutral(model)
    for name, value in positions.items():
        joint = model.joints[model.getJointId(name)]
        if is_continuous(joint):
            q_ref[joint.idx_q:joint.idx_q + 2] = (math.cos(value), math.sin(value))
        else:
            q_ref[joint.idx_q] = value
    locked = [i for i in range(1, model.njoints) if model.names[i] not in joints]
    if not locked:
        return model.copy()
    return pin.buildReducedModel(model, locked, q_ref)


def load_robot(urdf: str, source: str = 'robot_description',
               joints: Optional[Sequence[str]] = None,
               locked_joint_positions: Optional[Mapping[str, float]] = None,
               end_effector_frame: Optional[Frame] = None,
               armature: Optional[ArrayLike] = None) -> LoadedRobot:
    """Check a URDF, choose the coordinates and build the reduced model.

    Args:
        urdf: URDF text.
        source: Where it comes from, for messages ("robot_description",
            "urdf file 'x.urdf'", "robot_model 'panda'").
        joints: Joint names used as coordinates, in output order (default:
            the arm chain, see the module doc).
        locked_joint_positions: Mapping joint name -> position [rad or m] for
            locked joints (default: neutral; mimic joints follow their master).
        end_effector_frame: Frame name (or id) where h_e acts (default: the
            tip of the chain holding ``joints``).
        armature: Reflected motor inertia per joint in ``joints`` order
            [kg·m^2] (default zeros), set on the model before B is checked.

    Returns:
        LoadedRobot.

    Raises:
        DynamicsError: every refusal of the module doc, each naming its cause.
    """
    check_urdf_text(urdf, source)
    tree = parse_urdf_tree(urdf, source, MAX_JOINTS)
    full = _build(tree.model_xml(), source)
    if joints is None or len(joints) == 0:
        joints, _ = tree.arm_chain()
        if not joints:
            if not any(tree.is_coordinate(n) for n in tree.joints):
                raise InvalidParameterError('joints', [], f'{source} has no movable joint')
            raise structure.ambiguous_chain_error(tree, source)
    joints = tuple(str(j) for j in joints)
    if len(joints) > MAX_COORDINATES:
        raise ModelTooLargeError(source, 'generalized coordinates (joints)', len(joints),
                                 MAX_COORDINATES, 'MAX_COORDINATES',
                                 'choose the joints to serve with the joints parameter')
    check_joints(full, joints)
    structure.check_link_inertias(tree, joints, source)
    positions = locked_positions(full, joints, locked_joint_positions, tree)
    model = _reduce(full, joints, positions)
    v_index = coordinate_map(model, joints)['v_index']
    values = np.zeros(len(joints)) if armature is None else armature
    model_armature = model.armature.copy()
    model_armature[v_index] = as_coefficients('armature', values, len(joints), joints)
    model.armature = model_armature
    data = model.createData()
    structure.check_inertia(model, data, joints, tree, source)
    ee_name, ee_id = structure.end_effector(model, tree, joints, end_effector_frame)
    return LoadedRobot(model=model, data=data, joints=joints, base_frame=tree.root,
                       end_effector_frame=ee_name, end_effector_frame_id=ee_id,
                       locked_joint_positions=positions)
