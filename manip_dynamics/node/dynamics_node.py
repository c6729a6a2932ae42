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


"""dynamics_node: serves B, C, g, friction, J^T h_e and tau for each JointState.

The only module of manip_dynamics that imports rclpy. It is a thin layer:
parameters and messages in, :class:`manip_dynamics.core.model.DynamicsModel`
for the maths, preallocated messages out. The topic and parameter contract
is documented in the README (its tables are checked against this module).
"""

from array import array
import math
import os
import signal
import sys
import time
import traceback

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
from geometry_msgs.msg import WrenchStamped
import numpy as np
from rcl_interfaces.msg import FloatingPointRange
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.exceptions import ParameterException
from rclpy.exceptions import ParameterNotDeclaredException
from rclpy.exceptions import ParameterUninitializedException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_service import ParameterService
from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import MultiArrayDimension
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from manip_dynamics.core.acceleration import VelocityDifferentiator
from manip_dynamics.core.checks import model_checks
from manip_dynamics.core.errors import ConfigurationError
from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.errors import NonFiniteError
from manip_dynamics.core.errors import SampleError
from manip_dynamics.core.errors import UnknownJointError
from manip_dynamics.core.friction import Friction
from manip_dynamics.core.model import DEFAULT_GRAVITY
from manip_dynamics.core.model import DynamicsModel
from manip_dynamics.core.model import DynamicsTerms
from manip_dynamics.core.payload import payload_inertia
from manip_dynamics.node.health import classify
from manip_dynamics.node.health import SampleStats
from manip_dynamics.node.joint_index import NameIndex

NODE_NAME = 'dynamics_node'
#: Environment variable choosing main()'s executor: 'events' (default) or 'single'.
EXECUTOR_ENV = 'MANIP_DYNAMICS_EXECUTOR'
ACCELERATION_SOURCES = ('zero', 'topic', 'differentiate')
THROTTLE_S = 2.0
#: Largest relative |N + N^T| of N = Bdot - 2C (finite-difference Bdot) deemed skew.
SKEW_TOLERANCE = 1e-5

#: QoS of joint_states: reliable (what joint_state_broadcaster and drivers
#: publish), keep-last 5, so a burst is dropped from the old end and the
#: node keeps serving the latest state.
JOINT_STATE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                             reliability=ReliabilityPolicy.RELIABLE)
#: QoS of every output: reliable, keep-last 5.
OUTPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                        reliability=ReliabilityPolicy.RELIABLE)
#: QoS of the robot_description topic, as robot_state_publisher publishes it.
DESCRIPTION_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: An output other than ``~/torques`` is published only while it has a subscriber;
#: subscriber counts are re-read this often while joint_states stream [s] ...
OUTPUT_REFRESH_S = 0.25
#: ... and on the first sample after a pause longer than this [s].
OUTPUT_IDLE_S = 0.02

#: Output topics, in publication order (``~/torques`` last), with their type.
OUTPUT_TOPICS = (
    ('~/inertia_matrix', Float64MultiArray),
    ('~/coriolis_matrix', Float64MultiArray),
    ('~/gravity_torques', JointState),
    ('~/coriolis_torques', JointState),
    ('~/friction_torques', JointState),
    ('~/external_torques', JointState),
    ('~/energy', Float64MultiArray),
    ('~/effort_command', Float64MultiArray),
    ('~/torques', JointState),
)

#: Outputs beyond the seed, published before ~/torques when enabled and subscribed:
#: the Jacobian and task-space inertia for every sample, the forward dynamics and
#: external-torque estimate for samples that carry measured efforts.
EXTRA_TOPICS = (
    ('~/jacobian', Float64MultiArray),
    ('~/task_space_inertia', Float64MultiArray),
    ('~/forward_acceleration', JointTrajectory),
    ('~/estimated_external_torques', JointState),
    ('~/estimated_wrench', WrenchStamped),
)

#: Parameters whose YAML value may be written with integers (``[0, 0, -9]``):
#: they are converted to doubles before declaration.
DOUBLE_PARAMETERS = ('friction.sign_epsilon', 'wrench_timeout', 'acceleration_filter_cutoff',
                     'joint_state_timeout', 'diagnostics_period', 'payload.mass')
DOUBLE_ARRAY_PARAMETERS = ('gravity', 'friction.viscous', 'friction.coulomb', 'armature',
                           'payload.com', 'payload.inertia')
LOCKED_PREFIX = 'locked_joint_positions.'

#: Parameters that may change at runtime; every other one is read-only.
RUNTIME_PARAMETERS = ('gravity', 'friction.viscous', 'friction.coulomb',
                      'friction.sign_epsilon', 'wrench_timeout', 'acceleration_source',
                      'acceleration_filter_cutoff', 'command_excludes_gravity',
                      'joint_state_timeout', 'payload.mass', 'payload.com',
                      'payload.inertia')


def matrix_layout(msg, n, m):
    """Set a Float64MultiArray layout to n x m row-major (dims 'rows', 'cols')."""
    msg.layout.dim = [MultiArrayDimension(label='rows', size=n, stride=n * m),
                      MultiArrayDimension(label='cols', size=m, stride=m)]
    msg.layout.data_offset = 0


def bind(msg, field, size):
    """Give a float64[] message field zeroed storage; return a writable numpy view of it.

    Writing into the view fills the field in place: no array.array is built and
    the field's setter (which copies) is not called per sample. The field must not
    be reassigned afterwards, or the view would no longer be the message's.
    """
    setattr(msg, field, array('d', bytes(8 * size)))
    return np.frombuffer(getattr(msg, field))


class Settings:
    """Runtime-changeable values, replaced as a whole so a sample never sees half."""

    __slots__ = ('gravity', 'friction', 'wrench_timeout', 'acceleration_source',
                 'cutoff', 'excludes_gravity', 'joint_state_timeout', 'payload')

    def __init__(self, values, joints):
        def get(name, default):
            value = values.get(name)
            return default if value is None else value

        gravity = np.array(get('gravity', DEFAULT_GRAVITY), dtype=float).reshape(-1)
        if gravity.size != 3:
            raise DimensionError('gravity', gravity.size, '3 ([x, y, z] in the base frame)')
        if not np.isfinite(gravity).all():
            raise NonFiniteError('gravity', int(np.flatnonzero(~np.isfinite(gravity))[0]))
        self.gravity = gravity
        self.friction = None
        if joints is not None:
            n = len(joints)
            self.friction = Friction(get('friction.viscous', np.zeros(n)),
                                     get('friction.coulomb', np.zeros(n)),
                                     get('friction.sign_epsilon', 0.0), names=joints)
        timeout = float(get('wrench_timeout', 0.5))
        if not math.isfinite(timeout) or timeout < 0.0:
            raise InvalidParameterError('wrench_timeout', timeout,
                                        'must be >= 0 [s] (0: never expires)')
        self.wrench_timeout = timeout
        source = get('acceleration_source', 'zero')
        if source not in ACCELERATION_SOURCES:
            raise InvalidParameterError('acceleration_source', source,
                                        'must be one of ' + ', '.join(ACCELERATION_SOURCES))
        self.acceleration_source = source
        cutoff = float(get('acceleration_filter_cutoff', 50.0))
        if not math.isfinite(cutoff) or cutoff <= 0.0:
            raise InvalidParameterError('acceleration_filter_cutoff', cutoff,
                                        'must be a frequency > 0 [Hz]')
        self.cutoff = cutoff
        self.excludes_gravity = bool(get('command_excludes_gravity', False))
        stale = float(get('joint_state_timeout', 0.5))
        if not math.isfinite(stale) or stale <= 0.0:
            raise InvalidParameterError('joint_state_timeout', stale, 'must be > 0 [s]')
        self.joint_state_timeout = stale
        payload = (get('payload.mass', 0.0), get('payload.com', [0.0] * 3),
                   get('payload.inertia', [0.0] * 6))
        payload_inertia(*payload)  # validates: a non-physical payload is refused here
        self.payload = payload


class Served:
    """One loaded model with everything sized for it: indices and output messages."""

    def __init__(self, model, command_joints):
        self.model = model
        n = model.n
        joints = list(model.joint_names)
        self.joint_index = NameIndex(joints, 'joint_states')
        self.reference_index = NameIndex(joints, 'reference_acceleration')
        unknown = [j for j in command_joints if j not in joints]
        if unknown:
            raise UnknownJointError(unknown[0], joints, 'command_joints')
        if len(set(command_joints)) != len(command_joints):
            raise InvalidParameterError('command_joints', command_joints,
                                        'names must be unique')
        self.command_joints = list(command_joints)
        order = [joints.index(j) for j in command_joints]
        self.command_index = np.asarray(order, dtype=np.intp)
        self.command_identity = order == list(range(n))
        self.differentiator = VelocityDifferentiator(n, cutoff_hz=50.0)
        self.frame_ids = {}
        self.messages = {}
        for topic, msg_type in OUTPUT_TOPICS:
            msg = msg_type()
            if msg_type is JointState:
                msg.name = joints
            self.messages[topic] = msg
        for topic in ('~/inertia_matrix', '~/coriolis_matrix'):
            matrix_layout(self.messages[topic], n, n)
        energy = self.messages['~/energy']
        energy.layout.dim = [MultiArrayDimension(label='kinetic,potential', size=2, stride=2)]
        command = self.messages['~/effort_command']
        m = len(command_joints)
        command.layout.dim = [MultiArrayDimension(label='joints', size=m, stride=m)]
        # Every term is computed straight into its message's field (DynamicsModel
        # .compute_into), so a sample allocates no message and copies no array.
        out = self.messages
        torques = out['~/torques']
        terms = DynamicsTerms.empty(n)
        terms.B = bind(out['~/inertia_matrix'], 'data', n * n).reshape(n, n)
        terms.C = bind(out['~/coriolis_matrix'], 'data', n * n).reshape(n, n)
        terms.g = bind(out['~/gravity_torques'], 'effort', n)
        terms.coriolis = bind(out['~/coriolis_torques'], 'effort', n)
        terms.friction = bind(out['~/friction_torques'], 'effort', n)
        terms.external = bind(out['~/external_torques'], 'effort', n)
        terms.q = bind(torques, 'position', n)
        terms.qd = bind(torques, 'velocity', n)
        terms.tau = bind(torques, 'effort', n)
        self.terms = terms
        self.energy = bind(energy, 'data', 2)
        self.command = bind(command, 'data', m)
        self.extra = {topic: msg_type() for topic, msg_type in EXTRA_TOPICS}
        matrix_layout(self.extra['~/jacobian'], 6, n)
        matrix_layout(self.extra['~/task_space_inertia'], 6, 6)
        self.extra['~/forward_acceleration'].joint_names = joints
        self.extra['~/forward_acceleration'].points = [JointTrajectoryPoint()]
        self.extra['~/estimated_external_torques'].name = joints
        self.extra['~/estimated_wrench'].header.frame_id = model.base_frame
        # tau, B and C summed by dot products: one finiteness test of the result.
        self.finite = (terms.tau, terms.B.reshape(-1), terms.C.reshape(-1), np.ones(n),
                       np.ones(n * n))


class AtomicParameterService(ParameterService):
    """The standard parameter services, with set_parameters made all-or-nothing.

    rclpy applies each parameter of a set_parameters request on its own, so a
    request mixing a valid and an invalid value would half-apply. Here the
    request is applied atomically: either every value is set, or none is and
    every result carries the reason.
    """

    def _set_parameters_callback(self, request, response):
        node = self._get_node()
        params = [Parameter.from_parameter_msg(p) for p in request.parameters]
        try:
            result = node.set_parameters_atomically(params)
        except ParameterNotDeclaredException as err:
            result = SetParametersResult(successful=False, reason=str(err))
        for _ in params:
            response.results.append(SetParametersResult(
                successful=result.successful,
                reason=result.reason if result.successful else
                f'nothing in this request was applied: {result.reason}'))
        return response


class DynamicsNode(Node):
    """Subscribes to joint_states and publishes the terms of the equation of motion."""

    def __init__(self, **kwargs):
        kwargs.setdefault('start_parameter_services', False)
        super().__init__(NODE_NAME, **kwargs)
        self._parameter_service = AtomicParameterService(self)
        self._served = None
        self._settings = None
        self._wrench = None
        self._reference = None
        self._stats = SampleStats(time.monotonic())
        self._stale = False
        self._last_state = None
        self._log_after = {}
        self._rejected_inputs = {'external_wrench': 0, 'reference_acceleration': 0}
        self._coerce_integer_overrides()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self._declare_source_parameters()
        self._declare_model_parameters()
        self._declare_runtime_parameters()
        self._apply(self._build_settings({}, self._joints_or_none()), self._served)

        self._publishers_by_topic = {
            topic: self.create_publisher(msg_type, topic, OUTPUT_QOS)
            for topic, msg_type in OUTPUT_TOPICS}
        self._extra_publishers = {
            topic: self.create_publisher(msg_type, topic, OUTPUT_QOS)
            for topic, msg_type in EXTRA_TOPICS}
        self._extras_enabled = {
            '~/jacobian': self.get_parameter('publish_jacobian').value,
            '~/task_space_inertia': self.get_parameter('publish_task_space_inertia').value,
            '~/forward_acceleration': True, '~/estimated_external_torques': True,
            '~/estimated_wrench': True}
        self._extras_active = frozenset()
        self._active_topics = ('~/torques',)
        self._active = ()
        self._active_for = None
        self._refresh_after = 0.0
        self._previous_sample = -math.inf
        self.create_subscription(JointState, 'joint_states', self._on_joint_state,
                                 JOINT_STATE_QOS)
        self.create_subscription(WrenchStamped, '~/external_wrench',
                                 self._guarded('external_wrench', self._on_wrench), OUTPUT_QOS)
        self.create_subscription(JointTrajectory, '~/reference_acceleration',
                                 self._guarded('reference_acceleration', self._on_reference),
                                 OUTPUT_QOS)
        self._diagnostics = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        period = self.get_parameter('diagnostics_period').value
        self.create_timer(period, self._guarded('diagnostics', self._publish_diagnostics))
        self.create_timer(0.05, self._guarded('staleness', self._check_staleness))
        if self._served is None:
            self.create_subscription(String, 'robot_description',
                                     self._guarded('robot_description', self._on_description),
                                     DESCRIPTION_QOS)
            self.get_logger().info('waiting for the robot_description topic')
        else:
            self._log_ready()

    # -- parameters -------------------------------------------------------------------

    def _coerce_integer_overrides(self):
        """Accept YAML integers for double parameters: ``[0, 0, -9.81]`` or ``1``."""
        overrides = self._parameter_overrides
        for name, param in list(overrides.items()):
            if name in DOUBLE_ARRAY_PARAMETERS and param.type_ == Parameter.Type.INTEGER_ARRAY:
                overrides[name] = Parameter(name, Parameter.Type.DOUBLE_ARRAY,
                                            [float(v) for v in param.value])
            elif ((name in DOUBLE_PARAMETERS or name.startswith(LOCKED_PREFIX))
                  and param.type_ == Parameter.Type.INTEGER):
                overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(param.value))

    def _override(self, name, ptype):
        """Return the --params-file/CLI value for a parameter not yet declared, or None."""
        param = self._parameter_overrides.get(name)
        if param is None:
            return None
        if param.type_ != ptype:
            raise ConfigurationError(
                f"parameter '{name}': expected type {ptype.name}, got {param.type_.name} "
                f'({param.value!r})')
        return param.value

    def _declare(self, name, value, description, read_only, fp_range=None):
        descriptor = ParameterDescriptor(description=description, read_only=read_only)
        if fp_range is not None:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=fp_range[0], to_value=fp_range[1], step=0.0)]
        return self.declare_parameter(name, value, descriptor).value

    def _declare_source_parameters(self):
        self._declare('robot_description', '', 'URDF text of the robot (first model source; '
                      'empty: use urdf_path)', True)
        self._declare('urdf_path', '', 'Path of a URDF file (second model source; empty: '
                      'use the topic or robot_model)', True)
        self._declare('use_robot_description_topic', False,
                      'Wait for the robot_description topic (std_msgs/String, transient '
                      'local) when robot_description and urdf_path are empty', True)
        self._declare('robot_model', 'panda', 'example-robot-data robot name (last model '
                      'source), e.g. panda, ur5', True)

    def _declare_model_parameters(self):
        joints = self._override('joints', Parameter.Type.STRING_ARRAY)
        locked = {name[len(LOCKED_PREFIX):]: param.value
                  for name, param in self._parameter_overrides.items()
                  if name.startswith(LOCKED_PREFIX)}
        for name in locked:
            self._override(LOCKED_PREFIX + name, Parameter.Type.DOUBLE)
        ee = self._override('end_effector_frame', Parameter.Type.STRING)
        armature = self._override('armature', Parameter.Type.DOUBLE_ARRAY)
        command = self._override('command_joints', Parameter.Type.STRING_ARRAY)
        self._model_options = {'joints': joints or None, 'locked_joint_positions': locked,
                               'end_effector_frame': ee or None,
                               'armature': armature if armature else None}
        self._command_override = list(command) if command else None

        urdf = self.get_parameter('robot_description').value
        path = self.get_parameter('urdf_path').value
        use_topic = self.get_parameter('use_robot_description_topic').value
        robot = self.get_parameter('robot_model').value
        model = None
        if urdf:
            model = self._load('robot_description', DynamicsModel.from_urdf, urdf)
        elif path:
            model = self._load('urdf_path', DynamicsModel.from_urdf_file, path)
        elif not use_topic:
            if not robot:
                raise ConfigurationError(
                    'robot_model: empty; set robot_description, urdf_path, '
                    'use_robot_description_topic or an example-robot-data name')
            model = self._load('robot_model', DynamicsModel.from_robot_name, robot)
        if model is not None:
            self._served = self._make_served(model)

        n = model.n if model else None
        joints_default = list(model.joint_names) if model else Parameter.Type.STRING_ARRAY
        self._declare('joints', joints_default, 'Joints used as generalized coordinates, in '
                      'the order of every output (default: the arm chain of the URDF)', True)
        for name in locked:
            self._declare(LOCKED_PREFIX + name, Parameter.Type.DOUBLE,
                          f'Position at which {name} is locked [rad or m]', True)
        self._declare('end_effector_frame',
                      model.end_effector_frame if model else Parameter.Type.STRING,
                      'Frame at whose origin h_e acts (default: tip link of the arm chain)',
                      True)
        self._declare('armature', [0.0] * n if model else Parameter.Type.DOUBLE_ARRAY,
                      'Reflected motor/rotor inertia per joint, added to B [kg·m^2]', True)
        self._declare('command_joints', (self._served.command_joints if model
                                         else Parameter.Type.STRING_ARRAY),
                      'Joint order of ~/effort_command (default: joints)', True)

    def _load(self, parameter, factory, source):
        try:
            return factory(source, **self._model_options)
        except DynamicsError as err:
            text = str(err)
            if not text.startswith(('joints', 'locked_joint_positions', 'end_effector_frame',
                                    'armature')):
                text = f'{parameter}: {text}'
            raise ConfigurationError(text) from err

    def _make_served(self, model):
        command = self._command_override or list(model.joint_names)
        try:
            return Served(model, command)
        except DynamicsError as err:
            raise ConfigurationError(str(err)) from err

    def _declare_runtime_parameters(self):
        n = self._served.model.n if self._served else None
        zeros = [0.0] * n if n else Parameter.Type.DOUBLE_ARRAY
        self._declare('gravity', list(DEFAULT_GRAVITY),
                      'Gravity acceleration g0 in the base frame [m/s^2]', False)
        self._declare('friction.viscous', zeros,
                      'Viscous friction F_v per joint, >= 0 [N·m·s/rad or N·s/m]', False)
        self._declare('friction.coulomb', zeros,
                      'Coulomb friction F_s per joint, >= 0 [N·m or N]', False)
        self._declare('friction.sign_epsilon', 0.0, 'Coulomb sign smoothing velocity: '
                      'sign(qd) becomes tanh(qd/eps); 0 = exact sign [rad/s]', False,
                      (0.0, 1.0e3))
        self._declare('wrench_timeout', 0.5, 'A wrench received longer ago than this is no '
                      'longer applied; 0 = never expires [s]', False, (0.0, 3600.0))
        self._declare('acceleration_source', 'zero', 'Where qdd comes from: zero, topic '
                      '(~/reference_acceleration) or differentiate (filtered d(qd)/dt)', False)
        self._declare('acceleration_filter_cutoff', 50.0, 'Low-pass cutoff of the '
                      'differentiated acceleration [Hz]', False, (1.0e-3, 1.0e5))
        self._declare('command_excludes_gravity', False, 'Leave g out of ~/effort_command, '
                      'for robots that compensate gravity themselves (Franka, UR)', False)
        self._declare('joint_state_timeout', 0.5, 'joint_states older than this are stale: '
                      'a warning and a diagnostic, nothing published from old data [s]',
                      False, (1.0e-3, 3600.0))
        self._declare('diagnostics_period', 1.0, 'Period of the /diagnostics report [s]',
                      True, (1.0e-2, 3600.0))
        self._declare('payload.mass', 0.0, 'Mass of a payload held by the end effector '
                      '[kg]; 0 = none', False, (0.0, 1.0e4))
        self._declare('payload.com', [0.0, 0.0, 0.0], 'Payload centre of mass in the '
                      'end-effector frame [m]', False)
        self._declare('payload.inertia', [0.0] * 6, 'Payload inertia about its CoM, '
                      'end-effector axes: ixx, ixy, ixz, iyy, iyz, izz [kg·m^2]', False)
        self._declare('publish_jacobian', True, 'Publish ~/jacobian (6 x n, base axes)', True)
        self._declare('publish_task_space_inertia', True, 'Publish ~/task_space_inertia '
                      '(J B^-1 J^T)^-1 when J has full row rank', True)

    def _joints_or_none(self):
        return list(self._served.model.joint_names) if self._served else None

    def _current_values(self):
        values = {}
        for name in RUNTIME_PARAMETERS:
            try:
                values[name] = self.get_parameter(name).value
            except (ParameterNotDeclaredException, ParameterUninitializedException):
                pass  # not declared yet, or no value until the model is known
        return values

    def _build_settings(self, changes, joints):
        values = self._current_values()
        values.update(changes)
        try:
            return Settings(values, joints)
        except DynamicsError as err:
            raise ConfigurationError(str(err)) from err

    def _on_set_parameters(self, parameters):
        result = SetParametersResult(successful=True)
        changes = {p.name: p.value for p in parameters if p.name in RUNTIME_PARAMETERS}
        if not changes:
            return result
        for p in parameters:
            if p.name in ('gravity', 'friction.viscous', 'friction.coulomb', 'payload.com',
                          'payload.inertia') and \
                    p.type_ not in (Parameter.Type.DOUBLE_ARRAY, Parameter.Type.NOT_SET):
                result.successful = False
                result.reason = (f'{p.name}: expected a list of doubles (write 0.0, not 0), '
                                 f'got {p.type_.name}')
                return result
        try:
            self._build_settings(changes, self._joints_or_none())
        except ConfigurationError as err:
            result.successful = False
            result.reason = str(err)
        return result

    def _on_parameters_set(self, parameters):
        if not any(p.name in RUNTIME_PARAMETERS for p in parameters):
            return
        if self._settings is None:
            return  # still declaring: __init__ builds the settings once at the end
        self._apply(self._build_settings({}, self._joints_or_none()), self._served)

    def _apply(self, settings, served):
        """Make ``settings`` and ``served`` current, between two samples."""
        if served is not None:
            served.model.gravity = settings.gravity
            served.model.set_payload(*settings.payload)
            served.differentiator.set_cutoff(settings.cutoff)
            previous = self._settings
            if previous is None or settings.acceleration_source != \
                    previous.acceleration_source:
                served.differentiator.reset()
        self._settings = settings
        self._served = served

    # -- model from the robot_description topic -----------------------------------------

    def _on_description(self, msg):
        try:
            model = DynamicsModel.from_urdf(msg.data, **self._model_options)
            settings = self._build_settings({}, list(model.joint_names))
            served = self._make_served(model)
        except DynamicsError as err:
            self.get_logger().error(f'robot_description topic rejected, keeping the current '
                                    f'model: {err}')
            return
        self._apply(settings, served)
        self._log_ready()

    def _log_ready(self):
        model = self._served.model
        self.get_logger().info(
            f'serving {model.n} joints of {model.source} '
            f'[{", ".join(model.joint_names)}]; base frame {model.base_frame}, '
            f'end effector {model.end_effector_frame}')

    # -- inputs ---------------------------------------------------------------------------

    def _on_wrench(self, msg):
        served = self._served
        if served is None:
            return
        frame = msg.header.frame_id
        fid = served.frame_ids.get(frame)
        if fid is None:
            if not frame:
                self._reject_input('external_wrench', 'wrench_frame_empty',
                                   '~/external_wrench rejected: empty header.frame_id; give '
                                   'the frame whose axes it is in, e.g. '
                                   f'{served.model.base_frame}')
                return
            try:
                fid = served.model.frame_id(frame, 'external_wrench header.frame_id')
            except DynamicsError as err:
                self._reject_input('external_wrench', 'wrench_frame_unknown',
                                   f'~/external_wrench rejected: {err}')
                return
            served.frame_ids[frame] = fid
        f, m = msg.wrench.force, msg.wrench.torque
        h = np.array((f.x, f.y, f.z, m.x, m.y, m.z))
        if not np.isfinite(h).all():
            self._reject_input('external_wrench', 'wrench_non_finite',
                               '~/external_wrench rejected: non-finite component')
            return
        self._wrench = (h, fid, time.monotonic())

    def _on_reference(self, msg):
        served = self._served
        if served is None:
            return
        try:
            if not msg.points:
                raise SampleError('no points')
            acc = msg.points[0].accelerations
            if len(acc) != len(msg.joint_names):
                raise SampleError(f'points[0].accelerations has {len(acc)} entries for '
                                  f'{len(msg.joint_names)} joint_names')
            idx = served.reference_index.lookup(msg.joint_names)
            qdd = np.asarray(acc, dtype=float)[idx]
            if not np.isfinite(qdd).all():
                raise SampleError('non-finite acceleration')
        except DynamicsError as err:
            self._reject_input('reference_acceleration', 'reference',
                               f'~/reference_acceleration rejected: {err}')
            return
        self._reference = qdd

    def _acceleration(self, msg, qd, served, settings):
        source = settings.acceleration_source
        if source == 'zero':
            return None
        if source == 'topic':
            return self._reference
        stamp = msg.header.stamp
        t = stamp.sec + 1e-9 * stamp.nanosec
        return served.differentiator.update(t, np.zeros(served.model.n) if qd is None else qd)

    # -- health ---------------------------------------------------------------------------

    def _throttle(self, key):
        """Say whether call site ``key`` may log now (at most once per THROTTLE_S).

        rclpy's own ``throttle_duration_sec`` inspects the caller's frame on every call
        (~0.5 ms measured here), which would make each rejected message cost more than a
        computed one; this check costs a dictionary look-up.
        """
        now = time.monotonic()
        if now < self._log_after.get(key, 0.0):
            return False
        self._log_after[key] = now + THROTTLE_S
        return True

    def _reject_input(self, topic, key, text):
        self._rejected_inputs[topic] += 1
        if self._throttle(key):
            self.get_logger().warning(
                f'{text} ({self._rejected_inputs[topic]} {topic} messages rejected so far)')

    def _check_staleness(self):
        last = self._stats.last_sample
        if last is None or self._stale:
            return
        age = time.monotonic() - last
        timeout = self._settings.joint_state_timeout
        if age > timeout:
            self._stale = True
            if self._served is not None:
                self._served.differentiator.reset()
            self.get_logger().warning(
                f'no joint_states for {age:.2f} s (joint_state_timeout {timeout} s): nothing '
                'is published until a new sample arrives')

    def _publish_diagnostics(self):
        now = time.monotonic()
        figures = self._stats.report(now)
        served = self._served
        name = self.get_fully_qualified_name()
        inputs = DiagnosticStatus(name=f'{name}: joint_states', hardware_id=name)
        age = figures['last_sample_age_s']
        if served is None:
            inputs.level, inputs.message = DiagnosticStatus.WARN, 'waiting for robot_description'
        elif age is None:
            inputs.level, inputs.message = DiagnosticStatus.WARN, 'no joint_states received yet'
        elif self._stale:
            inputs.level = DiagnosticStatus.WARN
            inputs.message = f'stale: no joint_states for {age:.2f} s'
        else:
            inputs.level, inputs.message = DiagnosticStatus.OK, 'serving'
        wrench = self._wrench
        figures['wrench_age_s'] = None if wrench is None else now - wrench[2]
        for topic, count in self._rejected_inputs.items():
            figures[f'rejected_{topic}'] = count
        inputs.values = [KeyValue(key=k, value='' if v is None else f'{v:.6g}'
                                  if isinstance(v, float) else str(v))
                         for k, v in figures.items()]
        statuses = [inputs]
        if served is not None:
            model = DiagnosticStatus(name=f'{name}: model', hardware_id=served.model.source)
            model.level, model.message = DiagnosticStatus.OK, 'no state yet'
            values = {'source': served.model.source, 'joints': served.model.n,
                      'base_frame': served.model.base_frame,
                      'end_effector_frame': served.model.end_effector_frame}
            state = self._last_state
            if state is not None:
                q, qd = state
                checks = model_checks(served.model, q,
                                      np.zeros(served.model.n) if qd is None else qd)
                values.update(checks)
                healthy = checks['b_positive_definite'] and \
                    checks['skew_residual'] < SKEW_TOLERANCE
                model.level = DiagnosticStatus.OK if healthy else DiagnosticStatus.ERROR
                model.message = ('B(q) positive definite, Bdot - 2C skew-symmetric' if healthy
                                 else 'model check failed at the latest state')
            model.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
            statuses.append(model)
        array_msg = DiagnosticArray(status=statuses)
        array_msg.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(array_msg)

    # -- the hot path -----------------------------------------------------------------------

    def _guarded(self, where, callback):
        """Wrap a callback so that an unexpected exception cannot end the node."""
        def run(*args):
            try:
                callback(*args)
            except Exception as err:  # noqa: B902 - the node must outlive a bug here
                self._callback_failed(where, err)
        return run

    def _callback_failed(self, where, err):
        """Log an unexpected callback exception (throttled), unless shutting down."""
        if not self.context.ok():
            return  # a signal shut the context down under a running callback: a stop
        if where == 'joint_states':
            self._stats.reject('internal')
        if self._throttle(f'internal:{where}'):
            self.get_logger().error(
                f'{where}: unexpected {type(err).__name__}: {err}; nothing published for '
                f'this message, still serving\n{traceback.format_exc()}')

    def _on_joint_state(self, msg):
        try:
            self._serve_joint_state(msg)
        except Exception as err:  # noqa: B902 - see _guarded
            self._callback_failed('joint_states', err)

    def _serve_joint_state(self, msg):
        served = self._served
        if served is None:
            return
        settings = self._settings
        start = time.perf_counter()
        try:
            names = msg.name
            count = len(names)
            position = msg.position
            if len(position) != count:
                raise SampleError(f'position has {len(position)} entries for {count} names')
            idx = served.joint_index.lookup(names)
            q = np.frombuffer(position)[idx]
            velocity = msg.velocity
            if len(velocity) == 0:
                qd = None
            elif len(velocity) != count:
                raise SampleError(f'velocity has {len(velocity)} entries for {count} names')
            else:
                qd = np.frombuffer(velocity)[idx]
            qdd = None if settings.acceleration_source == 'zero' else \
                self._acceleration(msg, qd, served, settings)
            h_e = fid = None
            wrench = self._wrench
            if wrench is not None:
                if settings.wrench_timeout == 0.0 or \
                        time.monotonic() - wrench[2] <= settings.wrench_timeout:
                    h_e, fid = wrench[0], wrench[1]
            terms = served.model.compute_into(served.terms, q, qd, qdd, h_e, fid,
                                              settings.friction)
            tau, B, C, ones, ones_nn = served.finite
            if not math.isfinite(tau.dot(ones) + B.dot(ones_nn) + C.dot(ones_nn)
                                 + terms.kinetic + terms.potential):
                raise SampleError('the result overflowed (non-finite); inputs too large',
                                  'overflow')
        except DynamicsError as err:
            stats = self._stats
            stats.reject(classify(err))
            if self._throttle('joint_states'):
                self.get_logger().warning(
                    f'joint_states sample rejected ({stats.rejected_total} so far): {err}')
            return
        now = time.monotonic()
        self._sample_effort = (msg.effort, idx, len(names))
        self._publish(msg.header, terms, served, settings, now)
        self._stats.accept(now, time.perf_counter() - start)
        # q and qd are this sample's own arrays (gathered by index), not the
        # reused message buffers, so a later rejected sample cannot alter them.
        self._last_state = (q, qd)
        if self._stale:
            self._stale = False
            self.get_logger().info('joint_states resumed')

    def _refresh_outputs(self, served):
        """Re-read subscriber counts: publish only what someone listens to (and ~/torques)."""
        self._extras_active = frozenset(
            topic for topic, publisher in self._extra_publishers.items()
            if self._extras_enabled[topic] and publisher.get_subscription_count() > 0)
        active = tuple(topic for topic, _ in OUTPUT_TOPICS if topic == '~/torques'
                       or self._publishers_by_topic[topic].get_subscription_count() > 0)
        if active != self._active_topics or served is not self._active_for:
            self._active_topics = active
            self._active_for = served
            self._active = tuple((self._publishers_by_topic[t].publish, served.messages[t],
                                  isinstance(served.messages[t], JointState))
                                 for t in active)

    def _publish_extras(self, header, terms, served, settings):
        """Build and publish the enabled, subscribed outputs beyond the seed."""
        active = self._extras_active
        model = served.model
        extra = served.extra
        q, qd = terms.q, terms.qd
        J = None
        if '~/jacobian' in active or '~/task_space_inertia' in active:
            J = model.jacobian(q)
        if '~/jacobian' in active:
            extra['~/jacobian'].data = array('d', J.tobytes())
            self._extra_publishers['~/jacobian'].publish(extra['~/jacobian'])
        if '~/task_space_inertia' in active:
            Lambda = model.task_space_inertia(q, B=terms.B, J=J)
            if Lambda is None:
                if self._throttle('task_space_inertia'):
                    self.get_logger().warning(
                        '~/task_space_inertia not published: J has no full row rank here '
                        f'({model.n} joints, or a singular configuration)')
            else:
                extra['~/task_space_inertia'].data = array('d', Lambda.tobytes())
                self._extra_publishers['~/task_space_inertia'].publish(
                    extra['~/task_space_inertia'])
        effort, idx, count = self._sample_effort
        measured = active & {'~/forward_acceleration', '~/estimated_external_torques',
                             '~/estimated_wrench'}
        if not measured or len(effort) != count:
            return  # no measured efforts in this sample: nothing to estimate from
        tau_meas = np.frombuffer(effort)[idx]
        if not np.isfinite(tau_meas).all():
            if self._throttle('effort'):
                self.get_logger().warning('joint_states effort has NaN/Inf: no forward '
                                          'dynamics or external-torque estimate')
            return
        if '~/forward_acceleration' in active:
            h = None if not terms.external.any() else terms.h_e
            qdd = model.forward_dynamics(q, qd, tau_meas, h, None, settings.friction)
            traj = extra['~/forward_acceleration']
            traj.header = header
            point = traj.points[0]
            point.positions = array('d', q.tobytes())
            point.velocities = array('d', qd.tobytes())
            point.accelerations = array('d', qdd.tobytes())
            self._extra_publishers['~/forward_acceleration'].publish(traj)
        # tau without J^T h_e is B qdd + C qd + F_v qd + F_s sign(qd) + g.
        tau_ext = tau_meas - (terms.tau - terms.external)
        if '~/estimated_external_torques' in active:
            js = extra['~/estimated_external_torques']
            js.header = header
            js.effort = array('d', tau_ext.tobytes())
            self._extra_publishers['~/estimated_external_torques'].publish(js)
        if '~/estimated_wrench' in active:
            if J is None:
                J = model.jacobian(q)
            h_est, *_ = np.linalg.lstsq(J.T, tau_ext, rcond=None)
            w = extra['~/estimated_wrench']
            w.header.stamp = header.stamp
            f, m = w.wrench.force, w.wrench.torque
            f.x, f.y, f.z, m.x, m.y, m.z = (float(v) for v in h_est)
            self._extra_publishers['~/estimated_wrench'].publish(w)

    def _publish(self, header, terms, served, settings, now):
        if now >= self._refresh_after or now - self._previous_sample > OUTPUT_IDLE_S \
                or served is not self._active_for:
            self._refresh_outputs(served)
            self._refresh_after = now + OUTPUT_REFRESH_S
        self._previous_sample = now
        if self._extras_active:
            self._publish_extras(header, terms, served, settings)
        active = self._active_topics
        if '~/energy' in active:
            energy = served.energy
            energy[0] = terms.kinetic
            energy[1] = terms.potential
        if '~/effort_command' in active:
            command = terms.tau - terms.g if settings.excludes_gravity else terms.tau
            served.command[:] = command if served.command_identity else \
                command[served.command_index]
        for publish, msg, stamped in self._active:
            if stamped:
                msg.header = header
            publish(msg)


def describe(err):
    """Return one readable line for a start-up error."""
    if isinstance(err, InvalidParameterValueException):
        # rclpy formats 'Invalid parameter value (v) for parameter. Reason: r': keep r,
        # which names the parameter and what it accepts.
        text = err.args[0] if err.args else str(err)
        return text.split('Reason: ', 1)[-1]
    return str(err)


def main(args=None):
    """Run dynamics_node until SIGINT/SIGTERM (exit 0); exit 1 on a configuration error."""
    try:
        return _run(args)
    except KeyboardInterrupt:
        # rclpy's SIGINT handler chains to Python's, so a KeyboardInterrupt can
        # land during clean-up after spin has already returned: still a clean stop.
        return 0


def spin(node):
    """Spin ``node`` until shutdown, with the executor measured fastest (BENCHMARKS.md).

    rclpy's EventsExecutor (C++, an event queue) costs less than half the CPU per message
    of SingleThreadedExecutor, which rebuilds its wait set in Python at every wake-up, at
    a cost that grows with the node's ~50 entities (publishers, their QoS event handlers,
    services, timers). In rclpy 7.1.6 its ``spin()`` busy-loops and runs no callback, so it
    is driven by ``spin_once``. ``MANIP_DYNAMICS_EXECUTOR=single`` selects ``rclpy.spin``.
    """
    choice = os.environ.get(EXECUTOR_ENV, 'events')
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        choice = 'single'
    if choice == 'single':
        rclpy.spin(node)
        return
    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    try:
        while node.context.ok():
            # short: a signal does not wake the event queue, the loop must notice it
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.shutdown()


def _run(args):
    # rclpy's own SIGINT handler (installed by init) shuts the context down, which
    # ends spin; it then chains to Python's handler, whose KeyboardInterrupt would
    # land inside whatever callback is running (the events executor logs that as a
    # FATAL callback error). A no-op Python handler leaves the stop to rclpy alone.
    signal.signal(signal.SIGINT, lambda signum, frame: None)
    # Absurd inputs (1e308) overflow inside numpy; every result is checked for
    # finiteness and such a sample is rejected, so numpy's own warning is noise.
    np.seterr(over='ignore', invalid='ignore')
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = DynamicsNode()
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ConfigurationError, DynamicsError, ParameterException) as err:
        rclpy.logging.get_logger(NODE_NAME).fatal(f'configuration error: {describe(err)}')
        code = 1
    except Exception:  # noqa: B902 - decided by rclpy.ok() below
        # A signal shuts the context down from rclpy's handler while spin may be
        # inside a wait or a callback; what it raises then (RCLError 'context is
        # not valid', a failed argument conversion) is the requested stop.
        if rclpy.ok():
            raise
    finally:
        # A second Ctrl-C must not interrupt the clean-up.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
