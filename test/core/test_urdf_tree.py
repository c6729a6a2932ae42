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

"""Tests of manip_dynamics.core.urdf_tree: URDFs refused before Pinocchio sees them.

urdfdom drops a malformed <inertial> with a line on stderr, so a link with
``mass value="nan"`` would silently weigh nothing; these URDFs must be refused
with a message naming the link or joint. Messages about the tree (undeclared
links, duplicates, several roots) and the documented size limits are checked
word for word where the wording is the point.
"""

import os

import pytest

from checks import chain
from checks import inertial
from checks import joint
from checks import link
from checks import robot
from manip_dynamics import DynamicsModel
from manip_dynamics.core import robot_model
from manip_dynamics.core.errors import ModelLoadError
from manip_dynamics.core.errors import ModelTooLargeError
from manip_dynamics.core.errors import UrdfError

GOOD = inertial(1.5, '0.2 0 0', (0.01, 0.0, 0.0, 0.02, 0.0, 0.03))


def two_links(second=GOOD, axis='0 0 1', origin='0.5 0 0', extra=''):
    """A two-joint arm; ``second`` is link2's body, ``axis``/``origin`` belong to joint2."""
    return robot(link('base'), link('link1', GOOD), link('link2', second),
                 joint('joint1', 'base', 'link1'),
                 joint('joint2', 'link1', 'link2', axis=axis, xyz=origin, extra=extra))


def load_error(urdf, error=ModelLoadError, **options):
    """Return the message of the error that loading ``urdf`` raises."""
    with pytest.raises(error) as info:
        DynamicsModel.from_urdf(urdf, **options)
    return str(info.value)


# -- masses, inertias and numbers -----------------------------------------------------


@pytest.mark.parametrize('body, reason', [
    (inertial(-1.0), "link 'link2': negative mass -1 kg: a mass must be >= 0 [kg]"),
    (inertial('nan'), "link 'link2': <mass value=\"nan\">: the mass must be a finite number"),
    (inertial('inf'), "link 'link2': <mass value=\"inf\">: the mass must be a finite number"),
    (inertial('1.5kg'), "link 'link2': <mass value=\"1.5kg\">: the mass must be a finite"),
    (GOOD.replace('<mass value="1.5"/>', ''), "link 'link2': <inertial> has no <mass"),
    (GOOD.replace('<inertia ', '<inertia_ '), "link 'link2': <inertial> has no <inertia"),
    (GOOD.replace('ixy="0.0" ', ''), "link 'link2': <inertia> has no ixy=\"...\": each inertia"),
    (inertial(1.5, inertia=(0.01, 0, 0, 0.02, 0, 'nan')), '<inertia izz="nan">'),
    (inertial(1.5, inertia=(0.01, 0, 0, 0.02, 0, -0.03)),
     "link 'link2': the inertia matrix has a negative principal moment -0.03 kg·m^2"),
    (inertial(1.5, inertia=(0.01, 0.5, 0, 0.02, 0, 0.03)), 'negative principal moment'),
    (inertial(1.5, com='0.2 nan 0'), "link 'link2': <origin xyz=\"0.2 nan 0\">: expected 3"),
    (inertial(1.5, com='0.2 0'), "link 'link2': <origin xyz=\"0.2 0\">: expected 3 finite"),
])
def test_malformed_inertial_is_refused_naming_the_link(body, reason):
    """Negative or non-finite masses, incomplete or indefinite inertias: refused by link name."""
    message = load_error(two_links(second=body), UrdfError)
    assert message.startswith('cannot load robot model from robot_description: '), message
    assert reason in message, message


@pytest.mark.parametrize('options, reason', [
    ({'axis': '0 0 0'}, "joint 'joint2': <axis xyz=\"0 0 0\"> has zero length: give the "
                        'direction of motion'),
    ({'axis': '0 nan 1'}, "joint 'joint2': <axis xyz=\"0 nan 1\">: expected 3 finite numbers"),
    ({'axis': '0 1'}, "joint 'joint2': <axis xyz=\"0 1\">: expected 3 finite numbers"),
    ({'origin': 'inf 0 0'}, "joint 'joint2': <origin xyz=\"inf 0 0\">: expected 3 finite"),
    ({'extra': '<dynamics damping="nan"/>'}, "joint 'joint2': <dynamics damping=\"nan\">"),
])
def test_malformed_joint_numbers_are_refused_naming_the_joint(options, reason):
    """A zero or non-finite axis, a non-finite origin or damping: refused by joint name."""
    message = load_error(two_links(**options), UrdfError)
    assert reason in message, message


@pytest.mark.parametrize('element, reason', [
    ('<joint name="j" type="revolut"><parent link="a"/><child link="b"/></joint>',
     "joint 'j': unknown type 'revolut'; known: revolute, continuous, prismatic, fixed"),
    ('<joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint>',
     "joint 'j': a revolute joint needs <limit lower upper effort velocity>"),
    ('<joint name="j" type="prismatic"><parent link="a"/><child link="b"/>'
     '<limit lower="0" upper="1" velocity="1"/></joint>',
     "joint 'j': <limit> has no effort=\"...\": must be a finite number"),
    ('<joint name="j" type="revolute"><parent link="a"/><child link="b"/>'
     '<limit lower="-1e999" upper="1" effort="1" velocity="1"/></joint>',
     "joint 'j': <limit lower=\"-1e999\">: must be a finite number"),
])
def test_joint_type_and_limits_are_checked(element, reason):
    """Unknown joint types and missing or non-finite limits say which joint and why."""
    urdf = robot(link('a'), link('b', GOOD), element)
    assert reason in load_error(urdf, UrdfError)


def test_non_physical_inertia_matters_only_where_a_chosen_joint_moves_it():
    """A negative principal moment is refused on a moving link, accepted on the base.

    A body fixed to the base enters none of B, C, g and J (TIAGo's URDF has
    such an antenna); one below a locked joint still moves with joint1.
    """
    bad = inertial(1e-6, inertia=(2.4e-8, 6.1e-8, 1.2e-8, 2.8e-8, 7.7e-9, 3.8e-8))
    on_base = robot(link('base'), link('antenna', bad), link('link1', GOOD),
                    joint('antenna_joint', 'base', 'antenna', 'fixed', axis=None),
                    joint('joint1', 'base', 'link1'))
    assert DynamicsModel.from_urdf(on_base).joint_names == ('joint1',)
    message = load_error(two_links(second=bad), UrdfError, joints=['joint1'])
    assert message.endswith("link 'link2': the inertia matrix has a negative principal moment "
                            '-3.52e-08 kg·m^2: it must be positive semi-definite (it moves '
                            "with joint 'joint1')"), message


def test_a_zero_axis_on_a_fixed_joint_is_ignored():
    """A fixed joint does not move: its axis, even a zero one, plays no role."""
    urdf = robot(link('base'), link('link1', GOOD), link('tool'),
                 joint('joint1', 'base', 'link1'),
                 joint('tool_joint', 'link1', 'tool', 'fixed', axis='0 0 0'))
    assert DynamicsModel.from_urdf(urdf).joint_names == ('joint1',)


@pytest.mark.parametrize('body', ['', inertial(0.0), inertial(0.0, inertia=(0,) * 6)])
def test_massless_links_parse(body):
    """No <inertial>, or mass 0, is a valid (massless) link: a tool frame, a virtual link."""
    urdf = robot(link('base'), link('link1', GOOD), link('tool', body),
                 joint('joint1', 'base', 'link1'),
                 joint('tool_joint', 'link1', 'tool', 'fixed', axis=None))
    model = DynamicsModel.from_urdf(urdf)
    assert model.end_effector_frame == 'tool'


# -- the tree: names, links, roots (issue 13, item 17) --------------------------------


def test_undeclared_parent_link_is_named():
    """A joint naming an undeclared link (Drake's 'world') says so, not 'found roots []'."""
    urdf = robot(link('base'), link('link1', GOOD),
                 joint('world_joint', 'world', 'base', 'fixed', axis=None),
                 joint('joint1', 'base', 'link1'))
    message = load_error(urdf, UrdfError)
    assert message == ("cannot load robot model from robot_description: joint 'world_joint': "
                       "parent link 'world' is not declared as a <link> "
                       '(declare <link name="world"/> or fix the name)'), message


def test_undeclared_child_link_is_named():
    """A joint whose child link is not declared names the joint and the link."""
    urdf = robot(link('base'), joint('joint1', 'base', 'ghost'))
    assert "joint 'joint1': child link 'ghost' is not declared as a <link>" in load_error(urdf)


def test_duplicate_link_name_is_named():
    """Two links called 'base' say 'duplicate link name', not "found roots ['base', 'base']"."""
    urdf = robot(link('base'), link('base'), link('link1', GOOD),
                 joint('joint1', 'base', 'link1'))
    assert load_error(urdf, UrdfError) == ('cannot load robot model from robot_description: '
                                           "link 'base': duplicate link name 'base'")


def test_duplicate_joint_name_is_named():
    """Two joints of one name are refused by that name."""
    urdf = robot(link('base'), link('link1', GOOD), link('link2', GOOD),
                 joint('joint1', 'base', 'link1'), joint('joint1', 'link1', 'link2'))
    assert "joint 'joint1': duplicate joint name 'joint1'" in load_error(urdf, UrdfError)


def test_link_with_two_parents_is_refused():
    """A link that is the child of two joints (a closed loop) names both joints."""
    urdf = robot(link('base'), link('a', GOOD), link('b', GOOD),
                 joint('j1', 'base', 'a'), joint('j2', 'base', 'b'), joint('j3', 'a', 'b'))
    message = load_error(urdf, UrdfError)
    assert "joint 'j3': link 'b' is already the child of joint 'j2'" in message, message


def test_two_roots_are_both_named():
    """A URDF of two unconnected trees names both root links."""
    urdf = robot(link('base'), link('link1', GOOD), link('stand'),
                 joint('joint1', 'base', 'link1'))
    message = load_error(urdf)
    assert message == ('cannot load robot model from robot_description: URDF must be one tree '
                       "with one root link (a link that is no joint's child), found 2 root "
                       "links 'base', 'stand'"), message


def test_cycle_is_refused():
    """Links connected only in a loop are named as not connected to the root."""
    urdf = robot(link('base'), link('a', GOOD), link('b', GOOD), link('link1', GOOD),
                 joint('joint1', 'base', 'link1'), joint('ab', 'a', 'b'), joint('ba', 'b', 'a'))
    assert "links 'a', 'b' are not connected to the root link 'base'" in load_error(urdf)


def test_source_of_a_urdf_file_is_named(tmp_path):
    """Errors in a urdf_path say "urdf file '<path>'", not robot_description."""
    path = tmp_path / 'broken.urdf'
    cases = [('<robot name="r"><link name="a"', 'not valid XML'),
             ('<html/>', 'root element is <html>, expected <robot>'),
             (two_links(second=inertial(-2.0)), "link 'link2': negative mass")]
    for text, reason in cases:
        path.write_text(text, encoding='utf-8')
        with pytest.raises(ModelLoadError) as info:
            DynamicsModel.from_urdf_file(path)
        message = str(info.value)
        assert message.startswith(f"cannot load robot model from urdf file '{path}': "), message
        assert reason in message, message


def test_directory_as_urdf_path_says_so(tmp_path):
    """A directory given as the URDF file is reported as a directory, not as missing."""
    with pytest.raises(ModelLoadError) as info:
        DynamicsModel.from_urdf_file(tmp_path)
    assert str(info.value) == (f"cannot load robot model from urdf file '{tmp_path}': "
                               'is a directory, not a URDF file')


# -- size limits (issue 13, item 18) ------------------------------------------------


def test_urdf_text_beyond_the_byte_limit_is_refused():
    """A description over MAX_URDF_BYTES is refused, saying the size and the limit."""
    limit = robot_model.MAX_URDF_BYTES
    urdf = two_links()
    padded = urdf.replace('</robot>', '<!--' + 'x' * (limit - len(urdf)) + '--></robot>')
    size = len(padded.encode('utf-8'))
    assert size == limit + 7
    with pytest.raises(ModelTooLargeError) as info:
        DynamicsModel.from_urdf(padded)
    assert str(info.value) == (
        f'cannot load robot model from robot_description: {size} bytes of URDF text, more '
        f'than the limit of {limit} (manip_dynamics.core.robot_model.MAX_URDF_BYTES)')
    assert (info.value.found, info.value.limit) == (size, limit)
    assert DynamicsModel.from_urdf(urdf).n == 2, 'a small URDF loads'


def test_urdf_file_beyond_the_byte_limit_is_refused_unread(tmp_path):
    """A file over MAX_URDF_BYTES is refused from its size (a sparse file: nothing to read)."""
    path = tmp_path / 'huge.urdf'
    with open(path, 'wb') as stream:
        stream.truncate(robot_model.MAX_URDF_BYTES + 1)
    with pytest.raises(ModelTooLargeError) as info:
        DynamicsModel.from_urdf_file(path)
    assert str(info.value).startswith(
        f"cannot load robot model from urdf file '{path}': "
        f'{robot_model.MAX_URDF_BYTES + 1} bytes of URDF text, more than the limit of')
    assert os.path.getsize(path) == robot_model.MAX_URDF_BYTES + 1


def test_description_beyond_the_joint_limit_is_refused():
    """More <joint> elements than MAX_JOINTS are refused, even with one joint chosen."""
    limit = robot_model.MAX_JOINTS
    urdf = chain(1, tail_fixed=limit)
    with pytest.raises(ModelTooLargeError) as info:
        DynamicsModel.from_urdf(urdf, joints=['j1'])
    assert str(info.value) == (
        f'cannot load robot model from robot_description: {limit + 1} joints, more than the '
        f'limit of {limit} (manip_dynamics.core.robot_model.MAX_JOINTS)')
    model = DynamicsModel.from_urdf(chain(1, tail_fixed=limit - 1), joints=['j1'])
    assert model.n == 1 and model.end_effector_frame == f't{limit - 1}'


def test_coordinates_beyond_the_limit_are_refused_before_allocating():
    """More chosen joints than MAX_COORDINATES are refused (Data grows as n^3)."""
    limit = robot_model.MAX_COORDINATES
    with pytest.raises(ModelTooLargeError) as info:
        DynamicsModel.from_urdf(chain(limit + 1))
    message = str(info.value)
    assert message.startswith(
        f'cannot load robot model from robot_description: {limit + 1} generalized '
        f'coordinates (joints), more than the limit of {limit} '
        '(manip_dynamics.core.robot_model.MAX_COORDINATES)'), message
    assert DynamicsModel.from_urdf(chain(limit)).n == limit


def geometry_heavy_panda(links=40, shapes=60):
    """Return the Panda's URDF with fixed links of many box visuals and collisions."""
    text = robot_model.urdf_from_file(robot_model.urdf_path_from_robot_name('panda'))
    shape = '<geometry><box size="0.01 0.01 0.01"/></geometry>'
    pads = ''.join(
        f'<link name="pad{i}"><inertial><mass value="0.01"/><inertia ixx="1e-6" ixy="0" '
        f'ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>'
        + f'<visual>{shape}</visual><collision>{shape}</collision>' * shapes + '</link>'
        f'<joint name="padj{i}" type="fixed"><parent link="panda_link{i % 7}"/>'
        f'<child link="pad{i}"/><origin xyz="0 0.01 0"/></joint>' for i in range(links))
    return text.replace('</robot>', pads + '</robot>')


def test_pinocchio_builds_from_the_urdf_without_geometry(monkeypatch):
    """The model is built from the URDF without <visual>/<collision>, and is the same model.

    A 10 MB description of shapes held the GIL in Pinocchio for 0.5 s (the node's
    executor stalled although the load runs on a thread of its own); the parse is
    fed in chunks for the same reason.
    """
    import numpy as np
    import pinocchio as pin
    from xml.etree import ElementTree

    from manip_dynamics.core import urdf_tree

    text = geometry_heavy_panda()
    built = []
    real_build = pin.buildModelFromXML
    monkeypatch.setattr(robot_model.pin, 'buildModelFromXML',
                        lambda xml: built.append(xml) or real_build(xml))
    feeds = []
    real_parser = ElementTree.XMLParser

    class CountingParser(real_parser):
        def feed(self, data):
            feeds.append(len(data))
            return super().feed(data)
    monkeypatch.setattr(urdf_tree.ElementTree, 'XMLParser', CountingParser)
    model = DynamicsModel.from_urdf(text, joints=[f'panda_joint{i}' for i in range(1, 8)])
    assert len(built) == 1 and '<visual' not in built[0] and '<collision' not in built[0]
    assert max(feeds) <= urdf_tree.PARSE_CHUNK and sum(feeds) == len(text)
    assert len(feeds) >= len(text) // urdf_tree.PARSE_CHUNK
    # The same model as Pinocchio builds from the whole text (the pads' masses included,
    # the fingers at their neutral positions as the node locks them).
    monkeypatch.undo()
    full = real_build(text)
    assert full.nframes == real_build(built[0]).nframes
    q = np.linspace(-1.0, 1.0, 7)
    qp = pin.neutral(full)
    qp[:7] = q
    whole = full.createData()
    terms = model.compute(q)
    np.testing.assert_allclose(terms.g, pin.computeGeneralizedGravity(full, whole, qp)[:7],
                               atol=1e-9)
    np.testing.assert_allclose(terms.B, pin.crba(full, whole, qp)[:7, :7], atol=1e-9)
