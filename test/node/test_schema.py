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

"""The parameter schema, without ROS: specs, validators, snapshots, and bad schema files."""

import dataclasses
import textwrap

import pytest
from rclpy.parameter import Parameter

from manip_dynamics import DynamicsModel
from manip_dynamics.core.errors import ConfigurationError
from manip_dynamics.node import validators
from manip_dynamics.node.parameters import coerced
from manip_dynamics.node.parameters import PARAMETER_TYPES
from manip_dynamics.node.schema import Schema
from manip_dynamics.node.schema import TYPES

SCHEMA = Schema()
PANDA = tuple(f'panda_joint{i}' for i in range(1, 8))
PANDA_MODEL = DynamicsModel.from_robot_name('panda')


def context(**values):
    """A validation context for the Panda's joints with candidate ``values``."""
    candidate = {s.name: s.default for s in SCHEMA.specs if not s.is_pattern}
    candidate.update({k.replace('__', '.'): v for k, v in values.items()})
    return validators.Context(PANDA, candidate)


def test_specs_are_well_formed():
    """Unique names, known types, typed defaults, and the runtime/read-only split."""
    names = [s.name for s in SCHEMA.specs]
    assert len(names) == len(set(names))
    for spec in SCHEMA.specs:
        assert spec.type in TYPES and spec.type in PARAMETER_TYPES, spec.name
        assert spec.description, spec.name
        if spec.default is not None:
            assert isinstance(spec.default, TYPES[spec.type]), spec.name
            if spec.type == 'double_array':
                assert all(isinstance(v, float) for v in spec.default), spec.name
        # every default is valid, once the model resolves the empty ones
        SCHEMA.check(spec.name, validators.resolve_default(spec, PANDA_MODEL), context())
    assert set(SCHEMA.runtime_names) == {s.name for s in SCHEMA.specs if not s.read_only}
    assert 'gravity' in SCHEMA.runtime_names and 'joints' not in SCHEMA.runtime_names
    assert SCHEMA.spec('locked_joint_positions.panda_finger_joint1').name == \
        'locked_joint_positions.<joint>'
    assert SCHEMA.spec('locked_joint_positions.') is None
    assert SCHEMA.spec('no_such_parameter') is None


@pytest.mark.parametrize('name, value, needle', [
    ('wrench_timeout', 5000.0, 'wrench_timeout: must be in [0.0, 3600.0] [s]; got 5000.0'),
    ('wrench_timeout', float('nan'), 'must be in [0.0, 3600.0]'),
    ('acceleration_source', 'guess', 'acceleration_source: must be one of zero, topic, '
     "differentiate; got 'guess'"),
    ('gravity', [0.0, -9.81], 'gravity: expected length 3, got 2'),
    ('gravity', [0.0, float('inf'), -9.81], 'gravity[1]: must be in [-1000.0, 1000.0] [m/s²]'),
    ('gravity', [0.0, 0.0, 1e308], 'gravity[2]: must be in [-1000.0, 1000.0]'),
    ('payload.com', [0.0, 1e308, 0.0], 'payload.com[1]: must be in [-100.0, 100.0] [m]'),
    ('friction.viscous', [0.1] * 6, 'friction.viscous: expected length 7 (one per joint: '),
    ('friction.coulomb', [0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0],
     'friction.coulomb[3] (panda_joint4): must be finite and >= 0.0 [N·m (N)]'),
    ('friction.coulomb', [0.0, 0.0, float('nan'), 0.0, 0.0, 0.0, 0.0],
     'friction.coulomb[2] (panda_joint3): must be finite'),
    ('armature', [-0.1] * 7, 'armature[0] (panda_joint1): must be finite and >= 0.0'),
    ('command_joints', ['panda_joint1', 'panda_joint1'],
     "command_joints: names must be unique (['panda_joint1'] repeat)"),
    ('joints', ['a', 'b', 'a'], 'joints: names must be unique'),
    ('joint_state_timeout', 0.0, 'joint_state_timeout: must be in [0.001, 3600.0] [s]'),
    ('payload.mass', -1.0, 'payload.mass: must be in [0.0, 10000.0] [kg]'),
    ('locked_joint_positions.panda_finger_joint1', float('nan'),
     'locked_joint_positions.panda_finger_joint1: must be a finite number'),
    ('external_torque_estimator', 'kalman', 'external_torque_estimator: must be one of '
     "momentum_observer, inverse_dynamics; got 'kalman'"),
    ('observer_gain', 0.0, 'observer_gain: must be finite and > 0.0 [1/s]'),
    ('observer_gain', float('inf'), 'observer_gain: must be finite and > 0.0'),
    ('contact.torque_thresholds', [1.0] * 6 + [-1.0],
     'contact.torque_thresholds[6] (panda_joint7): must be finite and >= 0.0 [N·m (N)]'),
    ('contact.torque_thresholds', [1.0] * 3, 'contact.torque_thresholds: expected length 7'),
    ('contact.release_ratio', 0.0, 'contact.release_ratio: must be finite and > 0.0'),
    ('contact.release_ratio', 1.5, 'contact.release_ratio: must be in [0.0, 1.0]'),
    ('contact.force_threshold', -1.0, 'contact.force_threshold: must be finite and >= 0.0 [N]'),
    ('wrench_estimate_damping', float('nan'), 'wrench_estimate_damping: must be finite'),
    ('wrench_estimate_directions', ['force.x', 'moment.z'],
     "wrench_estimate_directions: unknown entries ['moment.z']; each must be one of force.x, "
     'force.y'),
    ('wrench_estimate_directions', [], 'wrench_estimate_directions: must not be empty'),
    ('wrench_estimate_directions', ['force.x', 'force.x'], 'names must be unique'),
    ('estimated_wrench_frame', 'panda_hand', 'estimated_wrench_frame: must be one of base, '
     'end_effector'),
])
def test_invalid_values_are_refused_with_a_named_reason(name, value, needle):
    """Each validator names the parameter, the expectation (with the unit) and the value."""
    with pytest.raises(ConfigurationError) as info:
        SCHEMA.check(name, value, context())
    assert needle in str(info.value)


def test_payload_is_judged_as_a_whole():
    """physical_payload reads the other payload values of the same request."""
    SCHEMA.check('payload.mass', 0.0, context())
    SCHEMA.check('payload.mass', 1.0, context(payload__mass=1.0, payload__inertia=[
        0.01, 0.0, 0.0, 0.01, 0.0, 0.01]))
    with pytest.raises(ConfigurationError, match='payload.inertia'):
        SCHEMA.check('payload.inertia', [1.0, 0, 0, 0.1, 0, 0.1],
                     context(payload__mass=1.0, payload__inertia=[1.0, 0, 0, 0.1, 0, 0.1]))


def test_per_joint_checks_wait_for_a_model():
    """Without a model (robot_description topic), the length is not judged yet."""
    SCHEMA.check('friction.viscous', [0.1] * 3, validators.Context(None, {}))


def test_integers_of_double_parameters_are_coerced():
    """YAML integers become doubles for double parameters only."""
    cases = [(Parameter('wrench_timeout', value=1), Parameter.Type.DOUBLE, 1.0),
             (Parameter('gravity', value=[0, 0, -9]), Parameter.Type.DOUBLE_ARRAY,
              [0.0, 0.0, -9.0]),
             (Parameter('locked_joint_positions.j', value=0), Parameter.Type.DOUBLE, 0.0)]
    for param, ptype, value in cases:
        result = coerced(SCHEMA.spec(param.name), param)
        assert result.type_ == ptype and result.value == value
    untouched = Parameter('robot_model', value='panda')
    assert coerced(SCHEMA.spec('robot_model'), untouched) is untouched
    assert coerced(None, Parameter('other', value=1)).type_ == Parameter.Type.INTEGER


def test_snapshot_is_frozen_typed_and_nested():
    """One frozen object: groups as attributes, arrays as tuples, patterns as a mapping."""
    values = {s.name: s.default for s in SCHEMA.specs if not s.is_pattern}
    values.update({'friction.viscous': [0.5] * 7, 'gravity': [0.0, 0.0, -1.0],
                   'locked_joint_positions.panda_finger_joint1': 0.02})
    snapshot = SCHEMA.snapshot(values)
    assert snapshot.friction.viscous == (0.5,) * 7
    assert snapshot.gravity == (0.0, 0.0, -1.0)
    assert snapshot.payload.mass == 0.0 and snapshot.wrench_timeout == 0.5
    assert dict(snapshot.locked_joint_positions) == {'panda_finger_joint1': 0.02}
    with pytest.raises(dataclasses.FrozenInstanceError):
        snapshot.wrench_timeout = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        snapshot.friction.viscous = ()
    with pytest.raises(TypeError):
        snapshot.locked_joint_positions['x'] = 1.0
    fields = {f.name: f.type for f in dataclasses.fields(snapshot)}
    assert fields['wrench_timeout'] is float and fields['joints'] is tuple
    assert dataclasses.is_dataclass(fields['friction'])


@pytest.mark.parametrize('entry, needle', [
    ('x: {type: double, default_value: 1.0, units: s}', "unknown keys ['units']"),
    ('x: {type: float}', "unknown type 'float'"),
    ('x: {type: double, validation: {"manip_dynamics::nope": []}}',
     'unknown validator manip_dynamics::nope'),
    ('x: {type: double, validation: {"bounds": [0, 1]}}', 'unknown validator bounds'),
])
def test_a_bad_schema_file_is_refused(tmp_path, entry, needle):
    """Typos in the schema itself fail loudly, naming the entry."""
    path = tmp_path / 'schema.yaml'
    path.write_text(textwrap.dedent(f"""
        dynamics_node:
          {entry}
        """))
    with pytest.raises(ConfigurationError, match=needle.replace('[', r'\[').replace(']', r'\]')):
        Schema(path)
