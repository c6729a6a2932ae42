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


"""A stand-in for the launch and launch_ros APIs the package's launch files use, to test them.

The launch_ros Python package is not on the pip path, so the tests cannot run
``ros2 launch``. :func:`fake_modules` builds importable ``launch``,
``launch.actions``, ``launch.conditions``, ``launch.substitutions``,
``launch_ros``, ``launch_ros.actions``, ``launch_ros.parameter_descriptions`` and
``launch_ros.substitutions`` modules whose classes take the keyword arguments of
their ROS 2 Jazzy namesakes and nothing else (a misspelled or Foxy-era keyword
such as ``node_executable`` is a TypeError, as it is there) and record them.
:func:`load_launch_file` imports a launch file against them and calls its
``generate_launch_description()``; :func:`resolve` then does what ``ros2 launch``
does with the result, after launch_ros's ``Node`` (Jazzy): arguments declared
in order (a default may use earlier ones), ``name:=value`` overrides, each
substitution performed, and per node the command line ``ros2 launch`` would
run::

    <prefix>/lib/<package>/<executable> <arguments...> --ros-args
        -r __node:=<name> -r __ns:=/<namespace> --params-file <file>...

where a parameter dict becomes a YAML file keyed by the node's full name, its
ParameterValue entries converted as launch_ros converts them (YAML-parsed,
checked against ``value_type``). A model, not launch itself: the real
``ros2 launch`` on a Jazzy install remains the reference.
"""

import importlib.util
import os
import sys
import tempfile
import types

import yaml

#: Keyword arguments of launch.actions.ExecuteProcess (and its bases) in Jazzy.
EXECUTE_PROCESS_KEYWORDS = {
    'cmd', 'prefix', 'name', 'cwd', 'env', 'additional_env', 'shell', 'sigterm_timeout',
    'sigkill_timeout', 'emulate_tty', 'output', 'output_format', 'cached_output', 'log_cmd',
    'on_exit', 'respawn', 'respawn_delay', 'respawn_max_retries', 'condition'}
#: Values ``output`` takes in Jazzy.
OUTPUTS = {'screen', 'log', 'both', 'own_log', 'full'}


class Substitution:
    """Base of the substitutions: ``perform(context)`` returns text."""

    def perform(self, context):
        """Return the text this substitution stands for."""
        raise NotImplementedError


def check_substitutions(value, what):
    """Raise TypeError unless ``value`` is SomeSubstitutionsType: text, a substitution, a list."""
    items = value if isinstance(value, (list, tuple)) else [value]
    for item in items:
        if not isinstance(item, (str, Substitution)):
            raise TypeError(f'{what}: {item!r} is not text or a substitution')


def perform(value, context):
    """Perform SomeSubstitutionsType: a list is concatenated, as launch does."""
    if isinstance(value, (list, tuple)):
        return ''.join(perform(item, context) for item in value)
    if isinstance(value, str):
        return value
    return value.perform(context)


class LaunchConfiguration(Substitution):
    """launch.substitutions.LaunchConfiguration(variable_name, *, default=None)."""

    def __init__(self, variable_name, *, default=None):
        check_substitutions(variable_name, 'LaunchConfiguration')
        self.variable_name = variable_name
        self.default = default

    def perform(self, context):
        """Return the configuration's value; fail like launch when it is not set."""
        name = perform(self.variable_name, context)
        if name in context.configurations:
            return context.configurations[name]
        if self.default is not None:
            return perform(self.default, context)
        raise LookupError(f"launch configuration '{name}' does not exist")


class PathJoinSubstitution(Substitution):
    """launch.substitutions.PathJoinSubstitution(substitutions), as in every Jazzy release.

    A list as one path component (concatenation) came with ros2/launch#838 in
    2025 and is not in every Jazzy install: refused here.
    """

    def __init__(self, substitutions):
        for item in substitutions:
            if not isinstance(item, (str, Substitution)):
                raise TypeError(f'PathJoinSubstitution component {item!r}: only text or one '
                                'substitution per component in every Jazzy release')
        self.substitutions = list(substitutions)

    def perform(self, context):
        """Join the performed components with os.path.join."""
        return os.path.join(*[perform(item, context) for item in self.substitutions])


class FindPackageShare(Substitution):
    """launch_ros.substitutions.FindPackageShare(package)."""

    def __init__(self, package):
        check_substitutions(package, 'FindPackageShare')
        self.package = package

    def perform(self, context):
        """Return <prefix>/share/<package>, the prefix from the context's package map."""
        package = perform(self.package, context)
        return os.path.join(context.prefix(package), 'share', package)


class ParameterValue:
    """launch_ros.parameter_descriptions.ParameterValue(value, *, value_type=None)."""

    def __init__(self, value, *, value_type=None):
        check_substitutions(value, 'ParameterValue')
        self.value = value
        self.value_type = value_type

    def evaluate(self, context):
        """Return the value as launch_ros does: YAML-parsed text, checked against value_type."""
        value = yaml.safe_load(perform(self.value, context))
        if self.value_type is not None and not isinstance(value, self.value_type):
            raise TypeError(f'parameter value {value!r} is not a {self.value_type.__name__}')
        return value


class IfCondition:
    """launch.conditions.IfCondition(predicate_expression)."""

    def __init__(self, predicate_expression):
        check_substitutions(predicate_expression, 'IfCondition')
        self.predicate_expression = predicate_expression

    def evaluate(self, context):
        """Return the predicate: 'true'/'1' or 'false'/'0' (any case), as launch accepts."""
        text = perform(self.predicate_expression, context).strip().lower()
        if text not in ('true', '1', 'false', '0'):
            raise ValueError(f'IfCondition: {text!r} is not a boolean')
        return text in ('true', '1')


class DeclareLaunchArgument:
    """launch.actions.DeclareLaunchArgument(name, *, default_value, description, choices)."""

    def __init__(self, name, *, default_value=None, description=None, choices=None, **kwargs):
        if not isinstance(name, str):
            raise TypeError(f'DeclareLaunchArgument name {name!r} is not text')
        unknown = set(kwargs) - {'condition'}
        if unknown:
            raise TypeError(f'DeclareLaunchArgument got unexpected keywords {sorted(unknown)}')
        if default_value is not None:
            check_substitutions(default_value, f'default_value of {name}')
        self.name = name
        self.default_value = default_value
        self.description = description
        self.choices = choices


class Node:
    """launch_ros.actions.Node with the keyword arguments of Jazzy."""

    def __init__(self, *, executable, package=None, name=None, namespace=None, exec_name=None,
                 parameters=None, remappings=None, ros_arguments=None, arguments=None,
                 **kwargs):
        unknown = set(kwargs) - EXECUTE_PROCESS_KEYWORDS
        if unknown:
            raise TypeError(f'Node got unexpected keywords {sorted(unknown)}')
        for what, value in (('executable', executable), ('package', package), ('name', name),
                            ('namespace', namespace)):
            if value is not None:
                check_substitutions(value, what)
        for what, values in (('arguments', arguments), ('ros_arguments', ros_arguments)):
            for value in values or ():
                check_substitutions(value, what)
        if parameters is not None and not isinstance(parameters, list):
            raise TypeError('Node parameters must be a list')
        if kwargs.get('output', 'log') not in OUTPUTS:
            raise ValueError(f'Node output {kwargs["output"]!r} is not one of {sorted(OUTPUTS)}')
        self.package = package
        self.executable = executable
        self.name = name
        self.namespace = namespace
        self.parameters = parameters or []
        self.remappings = remappings or []
        self.ros_arguments = ros_arguments
        self.arguments = arguments or []
        self.options = kwargs


class LaunchDescription:
    """launch.LaunchDescription(initial_entities)."""

    def __init__(self, initial_entities=None):
        self.entities = list(initial_entities or [])


def fake_modules():
    """Return {module name: module} for the launch and launch_ros modules above."""
    spec = {
        'launch': {'LaunchDescription': LaunchDescription, 'Substitution': Substitution},
        'launch.actions': {'DeclareLaunchArgument': DeclareLaunchArgument},
        'launch.conditions': {'IfCondition': IfCondition},
        'launch.substitutions': {'LaunchConfiguration': LaunchConfiguration,
                                 'PathJoinSubstitution': PathJoinSubstitution},
        'launch_ros': {},
        'launch_ros.actions': {'Node': Node},
        'launch_ros.parameter_descriptions': {'ParameterValue': ParameterValue},
        'launch_ros.substitutions': {'FindPackageShare': FindPackageShare},
    }
    modules = {}
    for name, members in spec.items():
        module = types.ModuleType(name)
        module.__dict__.update(members)
        if '.' not in name:
            module.__path__ = []  # a package, so that its submodules import
        modules[name] = module
    for name, module in modules.items():
        if '.' in name:
            parent, child = name.rsplit('.', 1)
            setattr(modules[parent], child, module)
    return modules


def load_launch_file(path):
    """Import a launch file against the fake modules; return its LaunchDescription."""
    saved = {name: sys.modules.get(name) for name in fake_modules()}
    sys.modules.update(fake_modules())
    try:
        spec = importlib.util.spec_from_file_location(
            'launch_file_' + os.path.basename(path).replace('.', '_'), path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        description = module.generate_launch_description()
    finally:
        for name, module in saved.items():
            if module is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = module
    assert isinstance(description, LaunchDescription), description
    return description


class Context:
    """What substitutions are performed against: configurations and package prefixes."""

    def __init__(self, prefixes):
        self.configurations = {}
        self._prefixes = prefixes

    def prefix(self, package):
        """Return the install prefix of ``package`` (as the ament index would)."""
        if package not in self._prefixes:
            raise LookupError(f"package '{package}' not found")
        return self._prefixes[package]


class ResolvedNode:
    """A node of a resolved launch description: its command line and parameter files."""

    def __init__(self, action, context, directory):
        self.action = action
        self.package = perform(action.package, context)
        self.executable = perform(action.executable, context)
        self.name = perform(action.name, context) if action.name is not None else None
        namespace = perform(action.namespace, context) if action.namespace is not None else ''
        self.namespace = '/' + namespace.strip('/')
        self.full_name = self.namespace.rstrip('/') + '/' + (self.name or '<unspecified>')
        self.path = os.path.join(context.prefix(self.package), 'lib', self.package,
                                 self.executable)
        self.parameter_files = []
        for index, entry in enumerate(action.parameters):
            if isinstance(entry, dict):
                values = {key: value.evaluate(context) if isinstance(value, ParameterValue)
                          else yaml.safe_load(perform(value, context))
                          for key, value in entry.items()}
                key = self.full_name if self.name else '/**'
                path = os.path.join(directory, f'{self.executable}_parameters_{index}.yaml')
                with open(path, 'w', encoding='utf-8') as stream:
                    yaml.safe_dump({key: {'ros__parameters': values}}, stream)
                self.parameter_files.append(path)
            else:
                self.parameter_files.append(perform(entry, context))
        self.argv = [self.path] + [perform(a, context) for a in action.arguments]
        if action.ros_arguments:
            self.argv += ['--ros-args'] + [perform(a, context) for a in action.ros_arguments]
        self.argv.append('--ros-args')
        if self.name:
            self.argv += ['-r', f'__node:={self.name}']
        self.argv += ['-r', f'__ns:={self.namespace}']
        for path in self.parameter_files:
            self.argv += ['--params-file', path]


def resolve(description, prefixes, overrides=None, directory=None):
    """Do what ``ros2 launch`` does with ``description``; return (configurations, nodes).

    Args:
        description: A LaunchDescription from :func:`load_launch_file`.
        prefixes: {package: install prefix}, as the ament index would give.
        overrides: {argument: value}, as ``name:=value`` on the command line.
        directory: Where parameter dicts are written (default: a new temporary one).
    """
    context = Context(prefixes)
    overrides = dict(overrides or {})
    declared = [e.name for e in description.entities if isinstance(e, DeclareLaunchArgument)]
    unknown = set(overrides) - set(declared)
    if unknown:
        raise LookupError(f'arguments {sorted(unknown)} are not declared: {declared}')
    context.configurations.update(overrides)
    directory = directory or tempfile.mkdtemp(prefix='launch_model_')
    nodes = []
    for entity in description.entities:
        if isinstance(entity, DeclareLaunchArgument):
            if entity.name not in context.configurations:
                if entity.default_value is None:
                    raise LookupError(f'required argument {entity.name} not given')
                context.configurations[entity.name] = perform(entity.default_value, context)
            if entity.choices is not None and \
                    context.configurations[entity.name] not in entity.choices:
                raise ValueError(f'{entity.name}: not one of {entity.choices}')
        elif isinstance(entity, Node):
            condition = entity.options.get('condition')
            if condition is None or condition.evaluate(context):
                nodes.append(ResolvedNode(entity, context, directory))
        else:
            raise TypeError(f'unexpected entity {entity!r}')
    return dict(context.configurations), nodes


def declared_arguments(description):
    """Return [(name, default_value)] of the description's DeclareLaunchArgument actions."""
    return [(e.name, e.default_value) for e in description.entities
            if isinstance(e, DeclareLaunchArgument)]
