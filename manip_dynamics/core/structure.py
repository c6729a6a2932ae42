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


"""Structural checks of a robot at load: mimic joints, a singular B, the end effector.

Each function raises the error that names what the user has to change; the
rules are those of :mod:`manip_dynamics.core.robot_model`, which calls them
from :func:`~manip_dynamics.core.robot_model.load_robot`.
"""

import math
from typing import Mapping
from typing import Optional
from typing import Sequence

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from manip_dynamics.core.checks import is_positive_definite
from manip_dynamics.core.errors import AmbiguousChainError
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.errors import MimicJointError
from manip_dynamics.core.errors import SingularInertiaError
from manip_dynamics.core.errors import UnknownFrameError
from manip_dynamics.core.errors import UrdfError
from manip_dynamics.core.frames import Frame
from manip_dynamics.core.urdf_tree import UrdfTree

SHOWN_CHAINS = 12
"""Serial chains listed in the error of a robot without a default arm."""


def _names(names: Sequence[str], limit: int = 8) -> str:
    text = ', '.join(f"'{n}'" for n in names[:limit])
    return text + (f', ... ({len(names)} in all)' if len(names) > limit else '')


def mimic_positions(tree: UrdfTree, joints: Sequence[str], positions: Mapping[str, float],
                    given: Mapping[str, float]) -> dict[str, float]:
    """Return the position of each mimic joint of a locked master, by its relation.

    Args:
        tree: The URDF tree.
        joints: The chosen joints.
        positions: Position of every locked 1-DoF joint [rad or m].
        given: The positions the caller gave (checked against the relation).

    Raises:
        MimicJointError: a mimic joint, or its master, is in ``joints``.
        InvalidParameterError: a given position breaks the mimic relation.
    """
    out: dict[str, float] = {}
    for name, info in tree.joints.items():
        mimic = info['mimic']
        if mimic is None:
            continue
        relation = f'q_{name} = {mimic.multiplier:g} * q_{mimic.master} + {mimic.offset:g}'
        if name in joints:
            follow = f"(it then follows '{mimic.master}')" if mimic.master not in joints else (
                f"and, since a mimic joint cannot follow a moving coordinate, '{mimic.master}' "
                f"too (both are then locked), or delete the <mimic> of '{name}' to serve both")
            raise MimicJointError(name, mimic.master, joints, (
                f"joint '{name}' is a mimic joint ({relation}), not an independent "
                f'coordinate: leave it out of joints {follow}'))
        if mimic.master in joints:
            raise MimicJointError(name, mimic.master, joints, (
                f"joint '{name}' mimics '{mimic.master}' ({relation}), which is in joints: "
                'a mimic joint cannot follow a moving coordinate (Pinocchio 4.1 gives a '
                f"wrong C and no ABA for mimic joints); leave '{mimic.master}' out of joints "
                f"to lock both, or delete the <mimic> of '{name}' and list '{name}' in "
                'joints (its state then comes from joint_states)'))
        master = positions.get(mimic.master, 0.0)
        value = mimic.multiplier * master + mimic.offset
        if name in given and abs(given[name] - value) > 1e-9 * (1.0 + abs(value)):
            raise InvalidParameterError(f'locked_joint_positions.{name}', given[name], (
                f"'{name}' mimics '{mimic.master}': its position is {mimic.multiplier:g} * "
                f'{master:g} + {mimic.offset:g} = {value:g}; give that value or leave it out'))
        out[name] = value
    return out


def check_link_inertias(tree: UrdfTree, joints: Sequence[str], source: str) -> None:
    """Refuse a non-physical inertia matrix on a link that a chosen joint moves.

    Raises:
        UrdfError: naming the link, its negative principal moment and the joint.
    """
    for name in joints:
        for link in tree.subtree_links(tree.joints[name]['child']):
            if link in tree.bad_inertias:
                raise UrdfError(source, 'link', link, (
                    f"{tree.bad_inertias[link]} (it moves with joint '{name}')"))


def ambiguous_chain_error(tree: UrdfTree, source: str) -> AmbiguousChainError:
    """Return the error for a robot whose tree branches before any unambiguous arm."""
    chains = tree.serial_chains()
    _, stop = tree.walk(tree.root)
    shown = '; '.join(f"[{', '.join(j)}] ({a} to {b})" for j, a, b in chains[:SHOWN_CHAINS])
    if len(chains) > SHOWN_CHAINS:
        shown += f'; ... ({len(chains)} chains in all)'
    return AmbiguousChainError(source, chains, (
        f"{source} branches into several chains at link '{stop}', so it has no default arm: "
        'list the joints to serve in joints, e.g. the joints of one chain, with those of '
        f'the chains above it if they move too. Serial chains: {shown}'))


def _random_configuration(model: pin.Model, rng: np.random.Generator) -> NDArray[np.float64]:
    """Draw a configuration, each joint uniform within its limits clipped to +-pi."""
    q = pin.neutral(model)
    for joint in model.joints[1:]:
        i = joint.idx_q
        if joint.nq == 2:
            angle = rng.uniform(-math.pi, math.pi)
            q[i:i + 2] = (math.cos(angle), math.sin(angle))
            continue
        lower = max(float(model.lowerPositionLimit[i]), -math.pi)
        upper = min(float(model.upperPositionLimit[i]), math.pi)
        if not lower < upper:
            lower, upper = -math.pi, math.pi
        q[i] = rng.uniform(lower, upper)
    return q


def check_inertia(model: pin.Model, data: pin.Data, joints: Sequence[str], tree: UrdfTree,
                  source: str, samples: int = 2, seed: int = 0) -> None:
    """Refuse joints whose B(q) is singular at every q (some joint moves no inertia).

    B is tested at ``samples`` random states (seeded): a B singular at all of
    them is singular by structure; a B singular only at special states is left
    to the per-state test :func:`~manip_dynamics.core.checks.is_positive_definite`.

    Raises:
        SingularInertiaError: naming the joints along B's null directions and
            the massless links they move.
    """
    rng = np.random.default_rng(seed)
    for _ in range(samples):
        B = pin.crba(model, data, _random_configuration(model, rng))
        if is_positive_definite(B):
            return
    B = np.triu(B) + np.triu(B, 1).T
    w, V = np.linalg.eigh(B)
    null = V[:, w <= 1e-9 * max(abs(w[-1]), 1e-300)]
    if null.shape[1] == 0:
        null = V[:, :1]
    weight = np.linalg.norm(null, axis=1)
    by_v = {model.joints[model.getJointId(n)].idx_v: n for n in joints}
    flagged = [n for n in joints if weight[model.joints[model.getJointId(n)].idx_v] > 0.1]
    flagged = flagged or [by_v[int(np.argmax(weight))]]
    links: list[str] = []
    all_massless = True
    for name in flagged:
        below = tree.subtree_links(tree.joints[name]['child'])
        massless = [link for link in below if tree.masses[link] == 0.0]
        all_massless = all_massless and len(massless) == len(below)
        links += [link for link in massless if link not in links]
    armature = model.armature[[model.joints[model.getJointId(n)].idx_v for n in flagged]]
    one = len(flagged) == 1
    who = f"joint '{flagged[0]}'" if one else f'joints {_names(flagged)} together'
    if all_massless:
        what = f"{'moves' if one else 'move'} only massless links {_names(links)} " \
               '(no <inertial>, or mass 0)'
    else:
        what = (f"{'moves' if one else 'move'} no inertia in one direction of motion (mass on "
                'the axis, no rotational inertia about it)')
    if not armature.any():
        what += f" and {'has' if one else 'have'} no armature"
    it = 'it' if one else 'them'
    raise SingularInertiaError(source, flagged, links, (
        f'B(q) is singular at every q: {who} {what}; give the links an <inertial>, set '
        f'armature for {_names(flagged)} (the reflected motor inertia [kg·m^2]), or leave '
        f'{it} out of joints to lock {it}'))


def chain_tips(tree: UrdfTree, joints: Sequence[str]) -> list[str]:
    """Return the tip link of each chain that holds chosen joints, in ``joints`` order.

    One tip per deepest chosen joint (one that is no other chosen joint's
    ancestor): the walk of :meth:`~manip_dynamics.core.urdf_tree.UrdfTree.walk`
    from its child link. Joints on one chain give one tip; two arms give two.
    """
    above = {j: set(tree.path(tree.joints[j]['child'])) - {j} for j in joints}
    deepest = [j for j in joints if not any(j in above[k] for k in joints)]
    tips: list[str] = []
    for name in deepest:
        tip = tree.walk(tree.joints[name]['child'])[1]
        if tip not in tips:
            tips.append(tip)
    return tips


def end_effector(model: pin.Model, tree: UrdfTree, joints: Sequence[str],
                 frame: Optional[Frame] = None) -> tuple[str, int]:
    """Return (name, id) of the end-effector frame in the reduced model.

    Args:
        model: The reduced model.
        tree: The URDF tree.
        joints: The chosen joints.
        frame: Frame name or id (None: the tip of the chain holding ``joints``;
            for joints on several branches, such as two arms, the tip of the
            branch of the last deepest joint listed).

    Raises:
        UnknownFrameError: no such frame.
        InvalidParameterError: no chosen joint moves the frame.
    """
    frames = {f.name: i for i, f in enumerate(model.frames)}
    tips = chain_tips(tree, joints)
    if frame is None or (isinstance(frame, str) and not frame):
        frame = None
        fid = frames[tips[-1]]
    elif isinstance(frame, (int, np.integer)) and 0 <= frame < len(model.frames):
        fid = int(frame)
    elif frame in frames:
        fid = frames[frame]
    else:
        raise UnknownFrameError(frame, frames, 'end_effector_frame')
    name = model.frames[fid].name
    if model.frames[fid].parentJoint == 0:
        raise InvalidParameterError('end_effector_frame', frame, (
            f"frame '{name}' moves with none of the joints {list(joints)}: its Jacobian is "
            'zero, so a wrench or payload there would be ignored; choose a frame that one '
            f'of them moves, e.g. {_names(tips)}'))
    return name, fid
