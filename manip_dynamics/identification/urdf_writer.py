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


"""The identified URDF: the nominal one with new ``<inertial>`` elements, nothing else changed.

Identification knows each moving body as a whole: body j is the child link of joint j
with every link fixed to it or below a locked joint
(:mod:`~manip_dynamics.identification.regressor`).
:func:`write_identified_urdf` writes body j's identified mass, centre of mass and
inertia about the centre of mass into the ``<inertial>`` of joint j's child link, in
that link's frame (which is joint j's frame), and makes the links merged into it
massless (mass 0, zero inertia): the model built from the result, with the same
joints and locked positions, is the identified one. Links that no chosen joint moves
(the base) keep their inertials; joints, limits, geometry and comments are kept.
"""

from typing import Dict
from typing import List
from typing import Sequence
from typing import Tuple
import xml.etree.ElementTree as ElementTree

import numpy as np
from numpy.typing import NDArray

from manip_dynamics.core.urdf_tree import parse_urdf_tree

INERTIA_KEYS = ('ixx', 'ixy', 'ixz', 'iyy', 'iyz', 'izz')


def bodies(urdf: str, joints: Sequence[str]) -> Dict[str, tuple]:
    """Return {joint: (its child link, [links merged into that body])} for chosen joints.

    The merged links are those below the child link through joints that are not
    chosen (fixed or locked joints), up to the next chosen joint.
    """
    tree = parse_urdf_tree(urdf)
    chosen = set(joints)
    out = {}
    for joint in joints:
        child = tree.joints[joint]['child']
        merged: List[str] = []
        stack = [child]
        while stack:
            link = stack.pop()
            for name, info in tree.children.get(link, ()):
                if name not in chosen:
                    merged.append(info['child'])
                    stack.append(info['child'])
        out[joint] = (child, merged)
    return out


def at_com(params: NDArray[np.float64]) -> Tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """Return (mass [kg], CoM [m], 3x3 inertia about the CoM [kg·m^2]) of ten parameters."""
    m = float(params[0])
    c = np.asarray(params[1:4], dtype=float) / m
    ixx, ixy, iyy, ixz, iyz, izz = (float(x) for x in params[4:10])
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    return m, c, inertia - m * (float(c @ c) * np.eye(3) - np.outer(c, c))


def _set_inertial(link: ElementTree.Element, mass: float, com: NDArray[np.float64],
                  inertia: NDArray[np.float64]) -> None:
    inertial = link.find('inertial')
    indent = link.text if link.text and not link.text.strip() else '\n    '
    if inertial is None:
        inertial = ElementTree.SubElement(link, 'inertial')
        if len(link) > 1:
            link[-2].tail = indent
        inertial.tail = indent[:-4] if indent.endswith('    ') else indent
    for child in list(inertial):
        inertial.remove(child)
    inner = indent + '    '
    inertial.text = inner
    ElementTree.SubElement(inertial, 'origin', {
        'xyz': ' '.join(repr(float(x) + 0.0) for x in com), 'rpy': '0 0 0'})
    ElementTree.SubElement(inertial, 'mass', {'value': repr(float(mass))})
    values = (inertia[0, 0], inertia[0, 1], inertia[0, 2], inertia[1, 1], inertia[1, 2],
              inertia[2, 2])
    ElementTree.SubElement(inertial, 'inertia', {
        key: repr(float(v) + 0.0) for key, v in zip(INERTIA_KEYS, values)})
    for child in inertial:
        child.tail = inner
    inertial[-1].tail = indent


def write_identified_urdf(urdf: str, joints: Sequence[str], links: NDArray[np.float64]) -> str:
    """Return the nominal URDF with each chosen joint's body set to identified parameters.

    Args:
        urdf: The nominal URDF text.
        joints: The chosen joints, in the order of ``links``.
        links: 10 n parameters (:class:`Regressor` order), each body's in its joint's
            frame, consistent (mass > 0).
    """
    parser = ElementTree.XMLParser(target=ElementTree.TreeBuilder(insert_comments=True))
    parser.feed(urdf)
    root = parser.close()
    by_name = {link.get('name'): link for link in root.findall('link')}
    for i, (joint, (child, merged)) in enumerate(bodies(urdf, joints).items()):
        mass, com, inertia = at_com(links[10 * i:10 * i + 10])
        _set_inertial(by_name[child], mass, com, inertia)
        for name in merged:
            if by_name[name].find('inertial') is not None:
                _set_inertial(by_name[name], 0.0, np.zeros(3), np.zeros((3, 3)))
    return '<?xml version="1.0"?>\n' + ElementTree.tostring(root, encoding='unicode') + '\n'
