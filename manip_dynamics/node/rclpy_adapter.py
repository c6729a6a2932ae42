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

"""Every use of rclpy's private API, in one place, with the version it was written for.

rclpy has no public way to do four things the node needs:

* read the start-up parameter values (params files, ``-p``) before declaring them, to
  validate them together and to warn about unknown names (:func:`parameter_overrides`);
* set read-only parameters after declaration, when a model from the robot_description
  topic gives ``joints`` & co. their values (:func:`set_read_only`);
* make ``set_parameters`` all or nothing, answer a malformed value with a reason instead
  of an exception that ends the node, and leave parameters without a value out of
  ``list_parameters`` (:class:`AtomicParameterService`, which overrides the standard
  parameter services' callbacks).

These are rclpy internals of ROS 2 Jazzy (rclpy 7.x). :func:`check_rclpy` runs at
start-up and refuses, with one line, an rclpy of another major version or one that lacks
them; ``MANIP_DYNAMICS_SKIP_RCLPY_CHECK=1`` skips the version part (the attributes are
still checked) for someone trying another distribution.
"""

import importlib.metadata
import os
from typing import Any
from typing import Optional
import xml.etree.ElementTree as ElementTree

from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import ParameterNotDeclaredException
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_service import ParameterService

from manip_dynamics.core.errors import ConfigurationError

#: The rclpy major version these internals were written for (ROS 2 Jazzy).
RCLPY_MAJOR = 7
#: Environment variable that skips the version check (not the attribute check).
SKIP_ENV = 'MANIP_DYNAMICS_SKIP_RCLPY_CHECK'
#: The private attributes used here: (owner, name).
PRIVATE = ((Node, '_set_parameters_atomically_common'),
           (ParameterService, '_set_parameters_callback'),
           (ParameterService, '_set_parameters_atomically_callback'),
           (ParameterService, '_list_parameters_callback'),
           (ParameterService, '_get_node'))


def rclpy_version() -> Optional[str]:
    """Return the version of the rclpy in use, or None when it cannot be told.

    A ROS 2 install gives it in rclpy's package.xml (the ament index); the pip wheels in
    their distribution metadata.
    """
    try:
        from ament_index_python.packages import get_package_share_directory
        path = os.path.join(get_package_share_directory('rclpy'), 'package.xml')
        version = ElementTree.parse(path).getroot().findtext('version')
        if version:
            return version.strip()
    except Exception:  # noqa: B902 - no ament index, no rclpy in it, unreadable: try pip's
        pass
    for distribution in ('rclpy', 'ros-jazzy-rclpy'):
        try:
            return importlib.metadata.version(distribution)
        except importlib.metadata.PackageNotFoundError:
            continue
    return None


def check_rclpy() -> None:
    """Refuse an rclpy these internals were not written for.

    Raises:
        ConfigurationError: another major version (unless :data:`SKIP_ENV` is set), or a
            private attribute is missing.
    """
    version = rclpy_version()
    if version is not None and not os.environ.get(SKIP_ENV):
        major = version.split('.', 1)[0]
        if major != str(RCLPY_MAJOR):
            raise ConfigurationError(
                f'rclpy {version}: manip_dynamics uses rclpy internals of ROS 2 Jazzy '
                f'(rclpy {RCLPY_MAJOR}.x) for its parameter services; use Jazzy, or set '
                f'{SKIP_ENV}=1 to try anyway')
    missing = [f'{owner.__name__}.{name}' for owner, name in PRIVATE
               if not hasattr(owner, name)]
    if missing:
        raise ConfigurationError(f'rclpy {version or "(unknown version)"} lacks {missing}, '
                                 'which manip_dynamics needs for its parameter services')


def parameter_overrides(node: Node) -> dict[str, Parameter]:
    """Return the node's start-up parameter values (a mutable dict rclpy declares from)."""
    return node._parameter_overrides


def set_read_only(node: Node, params: list[Parameter]) -> SetParametersResult:
    """Set declared parameters, read-only ones included, all or nothing.

    The on-set callbacks run as for any change (so they can validate).
    """
    descriptors = {p.name: node.describe_parameter(p.name) for p in params}
    return node._set_parameters_atomically_common(params, descriptors)


def has_value(node: Node, name: str) -> bool:
    """Say whether the declared parameter ``name`` has a value (is not uninitialized)."""
    try:
        node.get_parameter(name)
    except ParameterUninitializedException:
        return False
    return True


def same_value(a: Any, b: Any) -> bool:
    """Say whether two parameter values are equal (arrays compare element by element)."""
    if isinstance(a, (list, tuple)) or hasattr(a, 'tolist'):
        return b is not None and list(a) == list(b)
    return a == b


class AtomicParameterService(ParameterService):
    """The standard parameter services, with set_parameters made all-or-nothing.

    rclpy applies each parameter of a set_parameters request on its own, so a request
    mixing a valid and an invalid value would half-apply. Here the request is applied
    atomically: either every value is set, or none is and every result carries the
    reason. A read-only parameter given with its current value is not a change (``ros2
    param load`` of a dump or of the node's own config file sends every parameter), and
    a malformed value (an unknown ParameterValue type) is refused with a reason instead
    of ending the node; set_parameters_atomically follows the same rules.

    list_parameters names only the parameters that have a value. The per-model ones
    (``joints``, ``friction.*``, ...) have none until a model from the robot_description
    topic arrives; rclpy's get_parameters answers nothing at all for a request that
    names one of them, so ``ros2 param dump`` of a node still waiting for its model
    would print an empty mapping (and a restart from it would not wait for the topic).

    Args:
        node: The node (created with ``start_parameter_services=False``).
    """

    def _set_parameters_callback(self, request: Any, response: Any) -> Any:
        result = self._apply(request.parameters)
        response.results = [result for _ in request.parameters]
        return response

    def _set_parameters_atomically_callback(self, request: Any, response: Any) -> Any:
        response.result = self._apply(request.parameters)
        return response

    def _list_parameters_callback(self, request: Any, response: Any) -> Any:
        response = super()._list_parameters_callback(request, response)
        node = self._get_node()
        names = [name for name in response.result.names if has_value(node, name)]
        prefixes: list[str] = []
        for name in names:
            prefix = name.rpartition('.')[0]
            if prefix and prefix not in prefixes:
                prefixes.append(prefix)
        response.result.names = names
        response.result.prefixes = prefixes
        return response

    def _apply(self, messages: Any) -> SetParametersResult:
        """Apply rcl_interfaces/Parameter messages all or nothing; return one result."""
        node = self._get_node()
        try:
            params = [Parameter.from_parameter_msg(p) for p in messages]
        except (ValueError, TypeError, AttributeError) as err:
            return SetParametersResult(successful=False, reason='nothing in this request was '
                                       f'applied: malformed parameter value ({err})')
        changes = [p for p in params if not self._unchanged_read_only(node, p)]
        result = SetParametersResult(successful=True)
        if changes:
            try:
                result = node.set_parameters_atomically(changes)
            except ParameterNotDeclaredException as err:
                result = SetParametersResult(successful=False, reason=str(err))
        if not result.successful:
            result = SetParametersResult(
                successful=False, reason=f'nothing in this request was applied: {result.reason}')
        return result

    @staticmethod
    def _unchanged_read_only(node: Node, param: Parameter) -> bool:
        """Say whether ``param`` sets a read-only parameter to the value it has."""
        if node.has_parameter(param.name):
            if not has_value(node, param.name):
                return False
            descriptor = node.describe_parameter(param.name)
            current = node.get_parameter(param.name)
            return descriptor.read_only and current.type_ == param.type_ and \
                same_value(current.value, param.value)
        manager = getattr(node, 'parameters', None)
        return manager is not None and manager.is_model_value(param.name, param.value)
