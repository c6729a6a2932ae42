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

The wiring only: this module creates the node's publishers, subscriptions, timers and
services and hands each callback to the module that owns the job:

* :mod:`~manip_dynamics.node.parameters` (from the schema
  ``dynamics_node_parameters.yaml``): declaration, validation, snapshots;
* :mod:`~manip_dynamics.node.served_model`: the model source and everything sized for
  the loaded model;
* :mod:`~manip_dynamics.node.inputs`: the wrench and reference-acceleration latches;
* :mod:`~manip_dynamics.node.outputs`: the outputs table;
* :mod:`~manip_dynamics.node.serve`: the per-sample hot path;
* :mod:`~manip_dynamics.node.external_estimate`: the external-torque estimate and contact
  detection (per model); :mod:`~manip_dynamics.node.resets`: what ``~/reset_estimator``
  resets;
* :mod:`~manip_dynamics.node.payload_feature`: ~/payload and the payload estimation;
* :mod:`~manip_dynamics.node.trajectory_feature`: ~/trajectory, its check, efforts and
  retiming (a worker thread);
* :mod:`~manip_dynamics.node.torque_limits`: the URDF's effort limits;
* :mod:`~manip_dynamics.node.diagnostics`: warnings, staleness, /diagnostics;
* :mod:`~manip_dynamics.node.runtime`: the process (main, spin, signals, exit codes).

The topic and parameter contract is documented in doc/ (its tables are checked
against this node and generated from the schema).
"""

import difflib
import sys
import tempfile
import time
import traceback
from typing import Any
from typing import Callable
from typing import Optional
from typing import Sequence
from typing import TYPE_CHECKING
from typing import Union

import rclpy
from rclpy.clock import Clock
from rclpy.clock import ClockType
from rclpy.node import Node

from manip_dynamics.core.errors import ConfigurationError
from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.node import diagnostics
from manip_dynamics.node import interface
from manip_dynamics.node import params_files
from manip_dynamics.node import runtime
from manip_dynamics.node import served_model
from manip_dynamics.node.diagnostics import GraphWatch
from manip_dynamics.node.diagnostics import Staleness
from manip_dynamics.node.diagnostics import ThrottledLog
from manip_dynamics.node.health import SampleStats
from manip_dynamics.node.inputs import ReferenceLatch
from manip_dynamics.node.inputs import Rejection
from manip_dynamics.node.inputs import WrenchLatch
from manip_dynamics.node.interface import Endpoint
from manip_dynamics.node.model_source import load_from_parameters
from manip_dynamics.node.model_source import SOURCE_PARAMETERS
from manip_dynamics.node.outputs import OutputSet
from manip_dynamics.node.parameters import ParameterManager
from manip_dynamics.node.params_files import ParamsFile
from manip_dynamics.node.payload_feature import PayloadFeature
from manip_dynamics.node.rclpy_adapter import AtomicParameterService
from manip_dynamics.node.rclpy_adapter import check_rclpy
from manip_dynamics.node.rclpy_adapter import parameter_overrides
from manip_dynamics.node.resets import Resets
from manip_dynamics.node.schema import Snapshot
from manip_dynamics.node.serve import SampleServer
from manip_dynamics.node.served_model import ServedModel
from manip_dynamics.node.trajectory_feature import TrajectoryFeature

if TYPE_CHECKING:
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from std_srvs.srv import Trigger
    from trajectory_msgs.msg import JointTrajectory

NODE_NAME = 'dynamics_node'
#: Parameters rclpy declares itself.
ROS_PARAMETERS = ('use_sim_time', 'start_type_description_service')
#: Period of the staleness check [s].
STALENESS_PERIOD_S = 0.05
#: Period of the graph checks (twin node, /clock) [s].
GRAPH_PERIOD_S = 1.0


class DynamicsNode(Node):
    """Subscribes to joint_states and publishes the terms of the equation of motion.

    Raises:
        ConfigurationError, ParameterException: the start-up parameters do not describe
            a usable configuration (the process then exits 1, see runtime.run_node).
    """

    def __init__(self, params_files: Sequence[ParamsFile] = (), **kwargs: Any) -> None:
        check_rclpy()
        kwargs.setdefault('start_parameter_services', False)
        super().__init__(NODE_NAME, **kwargs)
        self._parameter_service = AtomicParameterService(self)
        self.log = ThrottledLog(self.get_logger())
        self.parameters = ParameterManager(self, self._on_parameters)
        self._check_given_parameters(params_files)
        served = self._load_model()
        self.stats = SampleStats(time.monotonic())
        self.staleness = Staleness(self.log)
        self.wrench = WrenchLatch()
        self.loader = served_model.DescriptionLoader()
        self.reference = ReferenceLatch()
        snapshot = self.parameters.snapshot
        #: Every publisher of the interface table, by name.
        self.topics = {e.name: interface.create(self, e) for e in interface.INTERFACE
                       if e.kind == 'out'}
        self.outputs = OutputSet(self.topics, snapshot)
        self.server = SampleServer(self.outputs, self.wrench, self.reference, self.stats,
                                   self.log)
        self.server.use(served)
        self.payload = PayloadFeature(self, self.server, self.topics)
        self.trajectory = TrajectoryFeature(self, self.server, self.topics)
        self.trajectory.preload(snapshot.trajectory.retiming)
        #: What ~/reset_estimator resets: a component registers a callback returning
        #: a phrase (see Resets); the external-torque estimate is the first.
        self.resets = Resets()
        self.resets.register('external torques', self._reset_external_estimate)
        self.resets.register('payload estimator', self.payload.reset)
        for endpoint in interface.INTERFACE:
            if endpoint.kind != 'out' and not endpoint.lazy:
                self._serve(endpoint)
        # Timers on the steady clock: with use_sim_time and no /clock, ROS-time timers
        # never fire, and nothing would tell the user.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.graph = GraphWatch(self, self.log, time.monotonic())
        self.create_timer(snapshot.diagnostics_period,
                          self._guarded('diagnostics', self._publish_diagnostics), clock=steady)
        self.create_timer(STALENESS_PERIOD_S, self._guarded('staleness', self._check_stale),
                          clock=steady)
        self.create_timer(GRAPH_PERIOD_S, self._guarded('graph', self._check_graph),
                          clock=steady)
        #: The last robot_description text submitted (or served from the start).
        self._description: Optional[str] = None if served is None else served.model.urdf
        if served is None:
            self._serve(interface.BY_NAME['robot_description'])
            self.get_logger().info('waiting for the robot_description topic')
        else:
            self._log_ready(served)
            self.payload.publish(served)

    def destroy_node(self) -> None:
        """Stop the trajectory worker, then destroy the node."""
        trajectory = getattr(self, 'trajectory', None)
        if trajectory is not None:  # None: the constructor failed before creating it
            trajectory.stop()
        super().destroy_node()

    # -- start-up -------------------------------------------------------------------------

    def _load_model(self) -> Optional[ServedModel]:
        """Declare the parameters around loading the model; return the ServedModel or None."""
        parameters = self.parameters
        parameters.declare(SOURCE_PARAMETERS, None)
        sources = {name: self.get_parameter(name).value for name in SOURCE_PARAMETERS}
        model = load_from_parameters(sources, served_model.model_options(parameters))
        parameters.check_start_up(model)
        served = None
        if model is not None:
            served = ServedModel(model, parameters.override('command_joints'))
        rest = [s.name for s in parameters.schema.specs
                if s.name not in SOURCE_PARAMETERS]
        parameters.declare(rest, model)
        snapshot = parameters.finish()
        if served is not None:
            served.configure(snapshot)
        return served

    def _check_given_parameters(self, files: Sequence[ParamsFile]) -> None:
        """Warn about params files that reach nothing here, and parameters we do not know."""
        logger = self.get_logger()
        fqn = self.get_fully_qualified_name()
        for info in params_files.unmatched_files(files, fqn):
            logger.warning(
                f'params file {info.path}: none of its entries {info.keys} applies to this '
                f'node, {fqn}; key it /**/{NODE_NAME}: (any namespace) or {fqn}:')
        for info in files:
            if info.coerced:
                logger.info(f'params file {info.path}: integers in {info.coerced} read as '
                            'doubles')
        schema = self.parameters.schema
        for name in parameter_overrides(self):
            if schema.spec(name) is None and name not in ROS_PARAMETERS and \
                    not name.startswith('qos_overrides.'):
                close = difflib.get_close_matches(name, schema.names, n=1)
                hint = f' (did you mean {close[0]}?)' if close else ''
                logger.warning(f"unknown parameter '{name}' ignored{hint}")

    def _log_ready(self, served: ServedModel) -> None:
        model = served.model
        self.get_logger().info(
            f'serving {model.n} joints of {model.source} '
            f'[{", ".join(model.joint_names)}]; base frame {model.base_frame}, '
            f'end effector {model.end_effector_frame}')
        unmoved = model.joints_not_moving_end_effector
        if unmoved:
            self.get_logger().warning(
                f'joints {list(unmoved)} do not move end_effector_frame '
                f"'{model.end_effector_frame}' (another branch of the robot): a wrench, the "
                'payload and the estimated wrench at it involve none of them; set '
                'end_effector_frame, or run one dynamics_node per arm')

    # -- callbacks ------------------------------------------------------------------------

    def _serve(self, endpoint: Endpoint) -> Any:
        """Create a subscription or service of the table, its callback guarded."""
        where = endpoint.name.removeprefix('~/')
        return interface.create(self, endpoint,
                                self._guarded(where, interface.resolve(self, endpoint.handler)))

    def _guarded(self, where: str, callback: Callable[..., Any]) -> Callable[..., Any]:
        """Wrap a callback so that an unexpected exception cannot end the node.

        A service callback's response is returned; after an exception, the request's
        response unchanged (a Trigger's success is then false).
        """
        def run(*args: Any) -> Any:
            try:
                return callback(*args)
            except Exception as err:  # noqa: B902 - the node must outlive a bug here
                self._callback_failed(where, err)
                return args[1] if len(args) == 2 else None
        return run

    def _callback_failed(self, where: str, err: Exception) -> None:
        """Log an unexpected callback exception (throttled), unless shutting down."""
        if not self.context.ok():
            return  # a signal shut the context down under a running callback: a stop
        if where == 'joint_states':
            self.stats.reject('internal')
        self.log.error(f'internal:{where}',
                       f'{where}: unexpected {type(err).__name__}: {err}; nothing published '
                       f'for this message, still serving\n{traceback.format_exc()}')

    def _on_joint_state(self, msg: 'JointState') -> None:
        try:
            if self.server.serve(msg) and self.staleness.stale:
                self.staleness.resumed()
        except Exception as err:  # noqa: B902 - see _guarded
            self._callback_failed('joint_states', err)

    def _on_wrench(self, msg: 'WrenchStamped') -> None:
        served = self.server.served
        if served is not None:
            now = time.monotonic()
            self._receive(self.wrench, lambda: self.wrench.receive(msg, served, now))

    def _on_reference(self, msg: 'JointTrajectory') -> None:
        served = self.server.served
        if served is not None:
            now = time.monotonic()
            self._receive(self.reference, lambda: self.reference.receive(msg, served, now))

    def _receive(self, latch: Union[WrenchLatch, ReferenceLatch],
                 receive: Callable[[], None]) -> None:
        try:
            receive()
        except Rejection as err:
            self.log.warning(err.key, f'~/{latch.topic} rejected: {err} ({latch.rejected} '
                             f'{latch.topic} messages rejected so far)')

    def _on_description(self, msg: 'String') -> None:
        # robot_state_publisher republishes its description (on a parameter change, a
        # restart): the same text again changes nothing, the estimators keep their state.
        if msg.data == self._description:
            self.get_logger().debug('robot_description: the same as the last one; kept')
            return
        self._description = msg.data
        parameters = self.parameters
        self.loader.submit(msg.data, served_model.model_options(parameters),
                           parameters.override('command_joints'))

    def _swap_loaded_models(self) -> None:
        """Serve the models the loader has built (on the executor, between two samples)."""
        for served, notes, error in self.loader.results():
            if served is not None:  # loaded (error is None): adopt and configure it
                try:
                    notes += [f'{name} is zeros (it had values for another robot)' for name in
                              self.parameters.adopt(served.model, served.parameter_values())]
                    served.configure(self.parameters.snapshot)
                except DynamicsError as err:
                    error = err
            if served is None or error is not None:
                self.get_logger().error(f'robot_description topic rejected, keeping the '
                                        f'current model: {error}')
                continue
            served.external_torques.restart('model')
            served.payload_feed.restarted = 'with the robot_description that arrived'
            self.server.use(served)
            if notes:
                self.get_logger().warning(f'new robot_description: {"; ".join(notes)}; set '
                                          'them again for its joints')
            self._log_ready(served)
            self.payload.publish(served)

    def _on_parameters(self, snapshot: Snapshot, names: list[str]) -> None:
        served = self.server.served
        if served is None:
            return
        try:
            served.configure(snapshot)
        except DynamicsError as err:  # validated before: a snapshot the model refuses is a bug
            self.get_logger().error(f'parameters {names} not applied: {err}')
            return
        if any(name.startswith('payload.') for name in names):
            self.payload.publish(served)

    def _reset_external_estimate(self) -> Optional[str]:
        served = self.server.served
        return None if served is None else served.external_torques.reset()

    def _on_reset_estimator(self, request: 'Trigger.Request',
                            response: 'Trigger.Response') -> 'Trigger.Response':
        response.success, response.message = self.resets.reset()
        self.get_logger().info(f'~/reset_estimator: {response.message}')
        return response

    def _check_stale(self) -> None:
        self._swap_loaded_models()
        now = time.monotonic()
        served = self.server.served
        self.staleness.check(self.stats, served, now)
        if served is not None:
            self.wrench.expire(now, served.params.wrench_timeout)

    def _check_graph(self) -> None:
        self.graph.check(time.monotonic(), self.stats)

    def _publish_diagnostics(self) -> None:
        msg = diagnostics.report(self.get_fully_qualified_name(), time.monotonic(),
                                 self.stats, self.server.served, self.server.last_state,
                                 self.staleness.stale, self.wrench, self.reference)
        served = self.server.served
        if served is not None:
            msg.status.append(served.limits.status(self.get_fully_qualified_name(),
                                                   served.params.command_clamp_to_limits))
        msg.header.stamp = self.get_clock().now().to_msg()
        self.topics['/diagnostics'].publish(msg)


def main(args: Optional[list[str]] = None) -> int:
    """Run dynamics_node until SIGINT/SIGTERM (exit 0); exit 1 on a configuration error."""
    return runtime.main_of(lambda: _run(sys.argv if args is None else args))


def _run(argv: list[str]) -> int:
    # The doubles-only copies of params files live as long as the process, not in /tmp.
    with tempfile.TemporaryDirectory(prefix='dynamics_node_') as directory:
        try:
            argv, files = params_files.prepare(argv, directory)
        except ConfigurationError as err:
            rclpy.logging.get_logger(NODE_NAME).fatal(f'configuration error: {err}')
            return 1
        return runtime.run_node(argv, lambda: DynamicsNode(params_files=files),
                                runtime.spin, NODE_NAME)


if __name__ == '__main__':
    sys.exit(main())
