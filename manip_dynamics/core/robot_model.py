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
link is the base frame Sigma_0 of the seed.

When no joints are chosen, the default is the robot's *arm chain*: walking
the URDF link tree from the root, the movable joints along the single branch
that holds movable joints, stopping before the first link whose children
hold more than one movable subtree (a gripper's fingers) or that ends the
chain. The link where the walk stops is the default end-effector frame
(``panda_hand`` for the Panda, ``wrist_3_link`` for the UR5).
"""

import math
import os
import xml.etree.ElementTree as ElementTree

import numpy as np
import pinocchio as pin

from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.errors import ModelLoadError
from manip_dynamics.core.errors import UnknownJointError
from manip_dynamics.core.errors import UnsupportedJointError

MOVABLE_URDF_TYPES = ('revolute', 'continuous', 'prismatic')


def urdf_from_file(path):
    """Read a URDF file and return its text.

    Args:
        path: Path of the URDF file.

    Raises:
        ModelLoadError: the file does not exist or cannot be read.
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ModelLoadError(f"urdf file '{path}'", 'no such file')
    try:
        with open(path, encoding='utf-8') as stream:
            return stream.read()
    except (OSError, UnicodeDecodeError) as err:
        raise ModelLoadError(f"urdf file '{path}'", str(err)) from err


def example_robot_names():
    """Return the robot names example-robot-data can load from a URDF."""
    import example_robot_data

    loaders = example_robot_data.robots_loader.ROBOTS
    return sorted(name for name, loader in loaders.items() if loader.urdf_filename)


def urdf_path_from_robot_name(name):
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


def parse_urdf_tree(urdf):
    """Parse the link/joint tree of a URDF string.

    Returns:
        (root_link, joints) where joints maps a joint name to a dict with
        keys ``type``, ``parent``, ``child`` and ``mimic`` (bool).

    Raises:
        ModelLoadError: not XML, not a <robot>, or not a single tree.
    """
    try:
        root = ElementTree.fromstring(urdf)
    except ElementTree.ParseError as err:
        raise ModelLoadError('robot_description', f'not valid XML: {err}') from err
    if root.tag != 'robot':
        raise ModelLoadError('robot_description',
                             f'root element is <{root.tag}>, expected <robot>')
    links = [link.get('name') for link in root.findall('link')]
    if not links:
        raise ModelLoadError('robot_description', 'URDF has no <link>')
    joints = {}
    for joint in root.findall('joint'):
        parent = joint.find('parent')
        child = joint.find('child')
        if parent is None or child is None:
            raise ModelLoadError('robot_description',
                                 f"joint '{joint.get('name')}' lacks <parent> or <child>")
        joints[joint.get('name')] = {
            'type': joint.get('type'),
            'parent': parent.get('link'),
            'child': child.get('link'),
            'mimic': joint.find('mimic') is not None,
        }
    children = {info['child'] for info in joints.values()}
    roots = [link for link in links if link not in children]
    if len(roots) != 1:
        raise ModelLoadError('robot_description',
                             f'URDF must be one tree with one root link, found roots {roots}')
    return roots[0], joints


def default_arm_chain(urdf):
    """Return (arm joint names, end-effector link) of a URDF by the rule in the module doc."""
    root, joints = parse_urdf_tree(urdf)
    kids = {}
    for name, info in joints.items():
        kids.setdefault(info['parent'], []).append((name, info))

    def movable(info):
        # A mimic joint moves (it makes a branch, e.g. a second finger) but
        # is not an independent coordinate.
        return info['type'] in MOVABLE_URDF_TYPES

    memo = {}

    def has_movable(link):
        if link not in memo:
            memo[link] = any(movable(info) or has_movable(info['child'])
                             for _, info in kids.get(link, ()))
        return memo[link]

    chain = []
    link = root
    seen = set()
    while link not in seen:
        seen.add(link)
        out = kids.get(link, [])
        branches = [(n, i) for n, i in out if movable(i) or has_movable(i['child'])]
        if len(branches) == 1:
            name, info = branches[0]
            if movable(info) and not info['mimic']:
                chain.append(name)
            link = info['child']
        elif not branches and len(out) == 1:
            link = out[0][1]['child']
        else:
            break
    return chain, link


def build_model(urdf, source='robot_description'):
    """Build a fixed-base Pinocchio model from URDF text.

    Raises:
        ModelLoadError: the URDF does not parse.
    """
    if not isinstance(urdf, str) or not urdf.strip():
        raise ModelLoadError(source, 'empty URDF')
    parse_urdf_tree(urdf)  # clear messages for malformed XML before Pinocchio's
    try:
        return pin.buildModelFromXML(urdf)
    except (RuntimeError, ValueError) as err:
        raise ModelLoadError(source, f'Pinocchio rejected the URDF: {err}') from err


def is_coordinate_joint(joint):
    """Say whether a Pinocchio joint model is usable as one generalized coordinate."""
    if joint.nv != 1:
        return False
    return joint.nq == 1 or is_continuous(joint)


def is_continuous(joint):
    """Say whether a joint is an unbounded revolute joint (nq = 2: cos, sin)."""
    return joint.nq == 2 and joint.nv == 1


def reduce_model(model, joints, locked_joint_positions=None):
    """Lock every joint not in ``joints`` and return the reduced model.

    Args:
        model: Full fixed-base Pinocchio model.
        joints: Names of the joints kept as generalized coordinates.
        locked_joint_positions: Optional mapping joint name -> position
            [rad or m] for locked joints; others lock at their neutral position.

    Returns:
        The reduced Pinocchio model (its joints in tree order).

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
    q_ref = pin.neutral(model)
    locked_joint_positions = dict(locked_joint_positions or {})
    for name, value in locked_joint_positions.items():
        if name not in names:
            raise UnknownJointError(name, [n for n in names if n not in joints],
                                    'locked_joint_positions')
        if name in joints:
            raise InvalidParameterError(f'locked_joint_positions.{name}', value,
                                        'a joint listed in joints cannot also be locked')
        try:
            value = float(value)
        except (TypeError, ValueError):
            value = math.nan
        if not math.isfinite(value):
            raise InvalidParameterError(f'locked_joint_positions.{name}', value,
                                        'must be a finite number [rad or m]')
        joint = model.joints[model.getJointId(name)]
        if not is_coordinate_joint(joint):
            raise UnsupportedJointError(name, joint.shortname())
        if is_continuous(joint):
            q_ref[joint.idx_q:joint.idx_q + 2] = (math.cos(value), math.sin(value))
        else:
            q_ref[joint.idx_q] = value
    locked = [model.getJointId(n) for n in names if n not in joints]
    if not locked:
        return model.copy()
    return pin.buildReducedModel(model, locked, q_ref)


def coordinate_map(model, joints):
    """Index arrays that turn per-joint scalars into Pinocchio's q and v.

    Returns:
        dict with ``v_index`` (model v index of each joint, in ``joints``
        order), ``q_scalar`` / ``q_scalar_src`` (q slots filled directly and
        the joint each comes from) and ``q_cos``, ``q_sin``, ``q_angle_src``
        for continuous joints.
    """
    v_index = np.empty(len(joints), dtype=np.intp)
    q_scalar, q_scalar_src, q_cos, q_sin, q_angle_src = [], [], [], [], []
    for i, name in enumerate(joints):
        joint = model.joints[model.getJointId(name)]
        v_index[i] = joint.idx_v
        if is_continuous(joint):
            q_cos.append(joint.idx_q)
            q_sin.append(joint.idx_q + 1)
            q_angle_src.append(i)
        else:
            q_scalar.append(joint.idx_q)
            q_scalar_src.append(i)
    as_index = np.asarray
    return {
        'v_index': v_index,
        'q_scalar': as_index(q_scalar, dtype=np.intp),
        'q_scalar_src': as_index(q_scalar_src, dtype=np.intp),
        'q_cos': as_index(q_cos, dtype=np.intp),
        'q_sin': as_index(q_sin, dtype=np.intp),
        'q_angle_src': as_index(q_angle_src, dtype=np.intp),
    }
