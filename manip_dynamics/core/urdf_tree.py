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


"""The link/joint tree of a URDF, read and checked before Pinocchio sees it.

Pinocchio's URDF parser (urdfdom) prints a malformed ``<inertial>`` to stderr
and keeps what it read before the fault: a link with ``mass value="nan"``
silently weighs nothing, one with a bad ``<inertia>`` becomes a point mass. A
negative mass or a zero-length ``<axis>`` is accepted and makes B indefinite
or singular. :func:`parse_urdf_tree` refuses these first, with a
:class:`~manip_dynamics.core.errors.UrdfError` naming the link or joint:

* every number (origins, axes, limits, mimic factors, masses, inertias) must
  be a finite decimal number; a movable joint's axis must not be zero;
* a mass must be >= 0 [kg]; an ``<inertial>`` needs ``<mass>`` and all six
  ``<inertia>`` entries. An inertia matrix with a negative principal moment is
  refused only on a link that a chosen joint moves: TIAGo's URDF has such a
  1 mg antenna on its base, where it enters no term (checked at load). The
  triangle inequality of principal moments is not required (the Allegro
  hand and the PR2 violate it);
* a joint has a known type; revolute and prismatic joints have a ``<limit>``
  with effort and velocity (urdfdom's rule); a ``<mimic>`` names another
  movable joint that is no mimic joint itself (one on a fixed joint, as in
  TALOS's URDF, is ignored);
* link and joint names are unique, every joint names declared links, a link
  has at most one parent joint, and the links form one tree (one root).

A link without ``<inertial>`` (or with mass 0) is accepted: tool frames and
virtual links are massless. Whether the chosen joints' B(q) is then singular
is decided on the built model (:func:`manip_dynamics.core.robot_model.load_robot`).

The tree also answers the structural questions of joint selection: the
default arm chain, the tip of the chain that holds given joints, and the
serial chains of a branching robot.
"""

import math
import re
from typing import Container
from typing import Mapping
from typing import Optional
from typing import Sequence
from typing import TypedDict
from typing import TypeVar
from typing import Union
import xml.etree.ElementTree as ElementTree

import numpy as np

from manip_dynamics.core.errors import ModelLoadError
from manip_dynamics.core.errors import ModelTooLargeError
from manip_dynamics.core.errors import UrdfError

MOVABLE_URDF_TYPES = ('revolute', 'continuous', 'prismatic')
URDF_JOINT_TYPES = MOVABLE_URDF_TYPES + ('fixed', 'floating', 'planar')

INERTIA_ATOL = 1e-12
"""Negative principal moments down to -(INERTIA_ATOL + 1e-9 |largest|) [kg·m^2] are
rounding (iCub's URDF has -6e-21), not errors."""

_NUMBER = re.compile(r'[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?')


class Mimic:
    """A ``<mimic>`` element: q = multiplier * q_master + offset."""

    __slots__ = ('master', 'multiplier', 'offset')

    def __init__(self, master: str, multiplier: float, offset: float) -> None:
        self.master = master
        self.multiplier = multiplier
        self.offset = offset


class JointInfo(TypedDict):
    """One checked <joint>: its type, its links, and its <mimic> (None if none)."""

    type: str
    parent: str
    child: str
    mimic: Optional[Mimic]


class UrdfTree:
    """The checked link/joint tree of a URDF.

    Attributes:
        root: Name of the root link (the base frame Sigma_0).
        masses: Link name -> mass [kg] (0 for a link without <inertial>).
        joints: Joint name -> dict with ``type``, ``parent``, ``child`` and
            ``mimic`` (a :class:`Mimic` or None), in URDF order.
        children: Link name -> list of (joint name, joint dict) leaving it.
        bad_inertias: Link name -> why its inertia matrix is not physical (a
            negative principal moment); refused only where a chosen joint moves
            the link (:func:`~manip_dynamics.core.structure.check_link_inertias`).
    """

    def __init__(self, root: str, masses: dict[str, float], joints: dict[str, JointInfo],
                 bad_inertias: Optional[Mapping[str, str]] = None) -> None:
        self.root = root
        self.masses = masses
        self.bad_inertias = dict(bad_inertias or {})
        self.joints = joints
        self.children: dict[str, list[tuple[str, JointInfo]]] = {}
        for name, info in joints.items():
            self.children.setdefault(info['parent'], []).append((name, info))
        self._moves: dict[str, bool] = {}
        #: The parsed <robot> element (set by :func:`parse_urdf_tree`).
        self.element: Optional[ElementTree.Element] = None

    def model_xml(self) -> str:
        """Return the URDF as Pinocchio's model builder needs it: without link geometry.

        ``<visual>`` and ``<collision>`` are dropped: the kinematic and inertial model
        does not read them, and in a description with many meshes or shapes they are
        most of the text, which Pinocchio's builder would parse in one call that holds
        the GIL (stalling the node's executor thread meanwhile). The geometry is dropped
        from the parsed tree itself (nothing else reads it).

        Raises:
            ModelLoadError: the tree was not built by :func:`parse_urdf_tree`.
        """
        element = self.element
        if element is None:
            raise ModelLoadError('UrdfTree', 'no parsed <robot> element (build the tree '
                                 'with parse_urdf_tree)')
        for link in element.findall('link'):
            if any(child.tag in GEOMETRY_TAGS for child in link):
                link[:] = [child for child in link if child.tag not in GEOMETRY_TAGS]
        return ElementTree.tostring(element, encoding='unicode')

    def is_coordinate(self, name: str) -> bool:
        """Say whether a joint is movable and not a mimic joint."""
        info = self.joints[name]
        return info['type'] in MOVABLE_URDF_TYPES and info['mimic'] is None

    def _has_movable(self, link: str) -> bool:
        # Iterative post-order: a deep chain must not hit Python's recursion limit.
        stack = [link]
        while stack:
            top = stack[-1]
            pending = [i['child'] for _, i in self.children.get(top, ())
                       if i['child'] not in self._moves]
            if pending:
                stack.extend(pending)
                continue
            stack.pop()
            self._moves[top] = any(i['type'] in MOVABLE_URDF_TYPES or self._moves[i['child']]
                                   for _, i in self.children.get(top, ()))
        return self._moves[link]

    def _branches(self, link: str) -> list[tuple[str, JointInfo]]:
        """Joints leaving ``link`` that lead to motion (mimic fingers count)."""
        return [(n, i) for n, i in self.children.get(link, ())
                if i['type'] in MOVABLE_URDF_TYPES or self._has_movable(i['child'])]

    def walk(self, link: str) -> tuple[list[str], str]:
        """Walk down from ``link`` while there is a single way on.

        Returns:
            (coordinate joints passed, link where the walk stops): the walk
            follows the one branch that holds movable joints, or the only
            child when nothing below moves, and stops at a link with several
            moving branches (a gripper's fingers) or at the end of the chain.
        """
        chain: list[str] = []
        while True:
            out = self.children.get(link, [])
            branches = self._branches(link)
            if len(branches) == 1:
                name, info = branches[0]
                if self.is_coordinate(name):
                    chain.append(name)
                link = info['child']
            elif not branches and len(out) == 1:
                link = out[0][1]['child']
            else:
                return chain, link

    def arm_chain(self) -> tuple[list[str], str]:
        """Return (default arm joints, their tip link): the walk from the root.

        The joints are [] when the walk stops at a branch point that is no
        hand: one of its branches branches again (arms, a head, wheels).
        """
        chain, tip = self.walk(self.root)
        for _, info in self._branches(tip):
            if len(self._branches(self.walk(info['child'])[1])) > 1:
                return [], tip
        return chain, tip

    def path(self, link: str) -> list[str]:
        """Return the joint names from the root down to ``link``."""
        parent_joint = {info['child']: name for name, info in self.joints.items()}
        path: list[str] = []
        while link in parent_joint:
            name = parent_joint[link]
            path.append(name)
            link = self.joints[name]['parent']
        return path[::-1]

    def subtree_links(self, link: str) -> list[str]:
        """Return ``link`` and every link below it, depth first."""
        links: list[str] = []
        stack = [link]
        while stack:
            top = stack.pop()
            links.append(top)
            stack.extend(i['child'] for _, i in reversed(self.children.get(top, [])))
        return links

    def serial_chains(self) -> list[tuple[list[str], str, str]]:
        """Return the serial pieces of the tree between branch points.

        Returns:
            List of (coordinate joints, from link, to link), depth first; a
            piece that holds no coordinate joint (only mimic joints) is left out.
        """
        chains: list[tuple[list[str], str, str]] = []
        pending: list[tuple[Optional[str], str]] = [(None, self.root)]
        while pending:
            joint, start = pending.pop(0)
            if joint is None:
                joints, tip = self.walk(start)
            else:
                joints, tip = self.walk(self.joints[joint]['child'])
                if self.is_coordinate(joint):
                    joints.insert(0, joint)
            if joints:
                chains.append((joints, start, tip))
            branches = self._branches(tip)
            if len(branches) > 1:
                pending = [(name, tip) for name, _ in branches] + pending
        return chains


def _number(text: Optional[str]) -> Optional[float]:
    """Return the finite float a URDF attribute holds, or None."""
    if text is None or not _NUMBER.fullmatch(text.strip()):
        return None
    value = float(text)
    return value if math.isfinite(value) else None


_Default = TypeVar('_Default')


def _vector(element: Optional[ElementTree.Element], attribute: str, default: _Default,
            size: int = 3) -> Union[list[float], _Default]:
    """Return an attribute holding ``size`` finite numbers, or raise ValueError."""
    text = element.get(attribute) if element is not None else None
    if element is None or text is None:
        return default
    values = [_number(part) for part in text.split()]
    numbers = [v for v in values if v is not None]
    if len(values) != size or len(numbers) != size:
        raise ValueError(f'<{element.tag} {attribute}="{text}">: expected {size} finite '
                         'numbers')
    return numbers


def _scalar(element: ElementTree.Element, attribute: str, what: str) -> float:
    text = element.get(attribute)
    value = _number(text)
    if text is None:
        raise ValueError(f'<{element.tag}> has no {attribute}="...": {what}')
    if value is None:
        raise ValueError(f'<{element.tag} {attribute}="{text}">: {what}')
    return value


def _check_origin(element: ElementTree.Element) -> None:
    origin = element.find('origin')
    _vector(origin, 'xyz', None)
    _vector(origin, 'rpy', None)


def _link_mass(link: ElementTree.Element) -> tuple[float, str]:
    """Check a link's <inertial>; return (mass [kg] (0 without one), inertia problem or '')."""
    inertial = link.find('inertial')
    if inertial is None:
        return 0.0, ''
    _check_origin(inertial)
    mass = inertial.find('mass')
    if mass is None:
        raise ValueError('<inertial> has no <mass value=...> [kg]')
    m = _scalar(mass, 'value', 'the mass must be a finite number [kg]')
    if m < 0.0:
        raise ValueError(f'negative mass {m:g} kg: a mass must be >= 0 [kg]')
    inertia = inertial.find('inertia')
    if inertia is None:
        raise ValueError('<inertial> has no <inertia ixx ixy ixz iyy iyz izz> [kg·m^2]')
    keys = ('ixx', 'ixy', 'ixz', 'iyy', 'iyz', 'izz')
    ixx, ixy, ixz, iyy, iyz, izz = (
        _scalar(inertia, k, 'each inertia entry must be a finite number [kg·m^2]')
        for k in keys)
    eigenvalues = np.linalg.eigvalsh(np.array([[ixx, ixy, ixz], [ixy, iyy, iyz],
                                               [ixz, iyz, izz]]))
    if eigenvalues[0] < -(INERTIA_ATOL + 1e-9 * abs(eigenvalues[-1])):
        return m, (f'the inertia matrix has a negative principal moment '
                   f'{eigenvalues[0]:.3g} kg·m^2: it must be positive semi-definite')
    return m, ''


def _joint_info(joint: ElementTree.Element, name: str) -> JointInfo:
    """Check one <joint> and return its dict (mimic master not yet resolved)."""
    kind = joint.get('type')
    if kind is None or kind not in URDF_JOINT_TYPES:
        raise ValueError(f"unknown type '{kind}'; known: {', '.join(URDF_JOINT_TYPES)}")
    parent, child = joint.find('parent'), joint.find('child')
    parent_link = None if parent is None else parent.get('link')
    child_link = None if child is None else child.get('link')
    if not parent_link or not child_link:
        raise ValueError('lacks <parent link=...> or <child link=...>')
    _check_origin(joint)
    axis_element = joint.find('axis')
    axis = _vector(axis_element, 'xyz', (1.0, 0.0, 0.0))
    if kind in MOVABLE_URDF_TYPES and math.hypot(*axis) < 1e-12:
        given = None if axis_element is None else axis_element.get('xyz')
        raise ValueError(f'<axis xyz="{given}"> has zero length: '
                         'give the direction of motion, e.g. xyz="0 0 1"')
    limit = joint.find('limit')
    if limit is None and kind in ('revolute', 'prismatic'):
        raise ValueError(f'a {kind} joint needs <limit lower upper effort velocity>')
    if limit is not None:
        for key in ('lower', 'upper', 'effort', 'velocity'):
            if limit.get(key) is not None or (key in ('effort', 'velocity')
                                              and kind in ('revolute', 'prismatic')):
                _scalar(limit, key, 'must be a finite number')
    dynamics = joint.find('dynamics')
    for key in ('damping', 'friction'):
        if dynamics is not None and dynamics.get(key) is not None:
            _scalar(dynamics, key, 'must be a finite number')
    mimic = None
    element = joint.find('mimic')
    if element is not None:
        master = element.get('joint')
        if not master:
            raise ValueError('<mimic> lacks joint="..." (the master joint)')
        factors = [1.0, 0.0]
        for i, key in enumerate(('multiplier', 'offset')):
            if element.get(key) is not None:
                factors[i] = _scalar(element, key, 'must be a finite number')
        mimic = Mimic(master, *factors)
    return {'type': kind, 'parent': parent_link, 'child': child_link, 'mimic': mimic}


def _shown(names: Sequence[str], limit: int = 10) -> str:
    text = ', '.join(f"'{n}'" for n in names[:limit])
    return text + (f', ... ({len(names)} in all)' if len(names) > limit else '')


def _unique_name(element: ElementTree.Element, kind: str, seen: Container[str],
                 source: str) -> str:
    """Return a <link>/<joint>'s name; refuse a missing or repeated one."""
    name = element.get('name')
    if not name:
        raise ModelLoadError(source, f'a <{kind}> has no name')
    if name in seen:
        raise UrdfError(source, kind, name, f"duplicate {kind} name '{name}'")
    return name


#: Characters handed to the XML parser at a time: a large URDF parsed off the executor
#: thread then gives the GIL back to it between chunks, where one call for the whole
#: text would hold it for the whole parse.
PARSE_CHUNK = 1 << 16

#: Link elements that only rendering and collision checking read; the dynamic model
#: does not depend on them (see :meth:`UrdfTree.model_xml`).
GEOMETRY_TAGS = ('visual', 'collision')


def _parse_xml(urdf: str) -> ElementTree.Element:
    parser = ElementTree.XMLParser()
    for start in range(0, len(urdf), PARSE_CHUNK):
        parser.feed(urdf[start:start + PARSE_CHUNK])
    return parser.close()


def parse_urdf_tree(urdf: str, source: str = 'robot_description',
                    max_joints: Optional[int] = None) -> UrdfTree:
    """Parse and check the link/joint tree of a URDF string.

    Args:
        urdf: URDF text.
        source: Where the text comes from, for messages (e.g. "urdf file 'x.urdf'").
        max_joints: Refuse more <joint> elements than this (None: no limit).

    Returns:
        UrdfTree.

    Raises:
        ModelLoadError: not XML, not a <robot>, or not a single tree.
        UrdfError: a link or joint is malformed (see the module doc).
        ModelTooLargeError: more than ``max_joints`` joints.
    """
    try:
        root = _parse_xml(urdf)
    except ElementTree.ParseError as err:
        raise ModelLoadError(source, f'not valid XML: {err}') from err
    if root.tag != 'robot':
        raise ModelLoadError(source, f'root element is <{root.tag}>, expected <robot>')
    elements = root.findall('joint')
    if max_joints is not None and len(elements) > max_joints:
        raise ModelTooLargeError(source, 'joints', len(elements), max_joints, 'MAX_JOINTS')
    masses: dict[str, float] = {}
    bad_inertias: dict[str, str] = {}
    for link in root.findall('link'):
        name = _unique_name(link, 'link', masses, source)
        try:
            masses[name], problem = _link_mass(link)
        except ValueError as err:
            raise UrdfError(source, 'link', name, str(err)) from None
        if problem:
            bad_inertias[name] = problem
    if not masses:
        raise ModelLoadError(source, 'URDF has no <link>')
    joints: dict[str, JointInfo] = {}
    parent_of: dict[str, str] = {}
    for joint in elements:
        name = _unique_name(joint, 'joint', joints, source)
        try:
            info = _joint_info(joint, name)
        except ValueError as err:
            raise UrdfError(source, 'joint', name, str(err)) from None
        for role, link_name in (('parent', info['parent']), ('child', info['child'])):
            if link_name not in masses:
                raise UrdfError(source, 'joint', name,
                                f"{role} link '{link_name}' is not declared as a <link> "
                                f'(declare <link name="{link_name}"/> or fix the name)')
        if info['child'] in parent_of:
            raise UrdfError(source, 'joint', name,
                            f"link '{info['child']}' is already the child of joint "
                            f"'{parent_of[info['child']]}': a link has one parent joint")
        parent_of[info['child']] = name
        joints[name] = info
    for info in joints.values():
        if info['type'] not in MOVABLE_URDF_TYPES:
            # TALOS's URDF has <mimic> on fixed joints: a fixed joint follows nothing.
            info['mimic'] = None
    for name, info in joints.items():
        mimic = info['mimic']
        if mimic is None:
            continue
        master = joints.get(mimic.master)
        if master is None or mimic.master == name:
            raise UrdfError(source, 'joint', name,
                            f"<mimic joint='{mimic.master}'> names no other joint")
        if master['mimic'] is not None:
            raise UrdfError(source, 'joint', name,
                            f"mimics '{mimic.master}', which is itself a mimic joint: "
                            'chains of mimic joints are not supported')
        if master['type'] not in MOVABLE_URDF_TYPES:
            raise UrdfError(source, 'joint', name,
                            f"mimics '{mimic.master}', a {master['type']} joint: the master "
                            'of a mimic joint must be revolute, continuous or prismatic')
    roots = [link for link in masses if link not in parent_of]
    if len(roots) != 1:
        found = f'{len(roots)} root links {_shown(roots)}' if roots else 'no root link'
        raise ModelLoadError(source, 'URDF must be one tree with one root link (a link that '
                             f"is no joint's child), found {found}")
    tree = UrdfTree(roots[0], masses, joints, bad_inertias)
    tree.element = root
    reached = set(tree.subtree_links(roots[0]))
    if len(reached) != len(masses):
        loose = [link for link in masses if link not in reached]
        raise ModelLoadError(source, f'links {_shown(loose)} are not connected to the root '
                             f"link '{roots[0]}': their joints form a cycle")
    return tree
