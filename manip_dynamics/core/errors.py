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


"""One exception family for everything the core refuses.

Every error is a :class:`DynamicsError` (a ``ValueError``), so a caller that
only wants to survive bad input catches one type. Subclasses carry the
offending name/value and the expectation, and build a message a user can act
on without reading the source.
"""

from typing import Iterable
from typing import Optional
from typing import Sequence


class DynamicsError(ValueError):
    """Base class of every error raised by manip_dynamics."""


class DimensionError(DynamicsError):
    """A vector or array has the wrong length."""

    def __init__(self, what: str, got: object, expected: object) -> None:
        self.what = what
        self.got = got
        self.expected = expected
        super().__init__(f'{what}: expected length {expected}, got {got}')


class NonFiniteError(DynamicsError):
    """A value is NaN or infinite."""

    def __init__(self, what: str, index: Optional[int] = None,
                 names: Optional[Sequence[str]] = None) -> None:
        self.what = what
        self.index = index
        where = ''
        if index is not None:
            where = f' at index {index}'
            if names is not None and 0 <= index < len(names):
                where += f' ({names[index]})'
        super().__init__(f'{what}: non-finite value (NaN or Inf){where}')


class UnknownNameError(DynamicsError):
    """A joint or frame name does not exist in the model."""

    kind = 'name'

    def __init__(self, name: object, known: Iterable[str], what: Optional[str] = None) -> None:
        self.name = name
        self.known = list(known)
        shown = ', '.join(self.known[:40])
        if len(self.known) > 40:
            shown += f', ... ({len(self.known)} in all)'
        prefix = f'{what}: ' if what else ''
        super().__init__(f"{prefix}unknown {self.kind} '{name}'; known: [{shown}]")


class UnknownJointError(UnknownNameError):
    """A joint name does not exist in the model (or is not a 1-DoF joint)."""

    kind = 'joint'


class UnknownFrameError(UnknownNameError):
    """A frame name does not exist in the model."""

    kind = 'frame'


class InvalidParameterError(DynamicsError):
    """A configuration value is out of its allowed range or malformed."""

    def __init__(self, name: str, value: object, expected: str) -> None:
        self.name = name
        self.value = value
        self.expected = expected
        super().__init__(f'{name}: {expected}; got {value!r}')


class UnsupportedJointError(DynamicsError):
    """A selected joint is not a 1-DoF revolute, continuous or prismatic joint."""

    def __init__(self, name: str, kind: str) -> None:
        self.name = name
        super().__init__(
            f"joint '{name}' of type {kind} is not supported as a generalized "
            'coordinate: use revolute, continuous or prismatic joints, or lock it')


class ModelLoadError(DynamicsError):
    """The robot model could not be loaded (missing file, bad URDF, unknown robot)."""

    def __init__(self, source: str, reason: str) -> None:
        self.source = source
        self.reason = reason
        super().__init__(f'cannot load robot model from {source}: {reason}')


class MissingJointError(DynamicsError):
    """A message lacks a configured joint, names a joint twice, or an unknown one."""

    def __init__(self, what: str, missing: Iterable[str] = (), duplicate: Iterable[str] = (),
                 unknown: Iterable[str] = ()) -> None:
        self.missing = list(missing)
        self.duplicate = list(duplicate)
        self.unknown = list(unknown)
        parts: list[str] = []
        if self.missing:
            parts.append(f'missing joint(s) {self.missing}')
        if self.duplicate:
            parts.append(f'duplicate joint name(s) {self.duplicate}')
        if self.unknown:
            parts.append(f'unknown joint(s) {self.unknown}')
        super().__init__(f'{what}: ' + ' and '.join(parts))


class ForeignSampleError(DynamicsError):
    """A message carries none of the configured joints (another device's joint states)."""

    def __init__(self, what: str) -> None:
        super().__init__(f'{what}: none of the configured joints')


class SampleError(DynamicsError):
    """A message is malformed (array lengths, overflow) and is dropped.

    Args:
        text: What is wrong.
        reason: The /diagnostics counter it adds to (``rejected.<reason>``).
    """

    def __init__(self, text: str, reason: str = 'length_mismatch') -> None:
        self.reason = reason
        super().__init__(text)


class ConfigurationError(DynamicsError):
    """The node's parameters do not describe a usable configuration."""


class UrdfError(ModelLoadError):
    """One link or joint of a URDF is malformed (a non-finite number, a negative mass...).

    Attributes:
        kind: ``'link'`` or ``'joint'``.
        name: The offending link or joint.
    """

    def __init__(self, source: str, kind: str, name: str, reason: str) -> None:
        self.kind = kind
        self.name = name
        super().__init__(source, f"{kind} '{name}': {reason}")


class ModelTooLargeError(ModelLoadError):
    """A robot description exceeds one of the documented size limits.

    Attributes:
        what: What was counted (``'bytes of URDF text'``, ``'joints'``, ...).
        found: The size found.
        limit: The largest size accepted.
    """

    def __init__(self, source: str, what: str, found: int, limit: int, constant: str,
                 hint: str = '') -> None:
        self.what = what
        self.found = found
        self.limit = limit
        text = (f'{found} {what}, more than the limit of {limit} '
                f'(manip_dynamics.core.robot_model.{constant})')
        super().__init__(source, text + (f'; {hint}' if hint else ''))


class SingularInertiaError(ModelLoadError):
    """The chosen joints' B(q) is singular at every q: some joint moves no inertia.

    Attributes:
        joints: The joints along B's null direction.
        links: The massless links those joints move.
    """

    def __init__(self, source: str, joints: Iterable[str], links: Iterable[str],
                 reason: str) -> None:
        self.joints = list(joints)
        self.links = list(links)
        super().__init__(source, reason)


class MimicJointError(InvalidParameterError):
    """A mimic joint would have to follow a joint chosen as coordinate, or is chosen itself.

    Attributes:
        mimic: The mimic joint.
        master: The joint it mimics.
    """

    def __init__(self, mimic: str, master: str, joints: Iterable[str], expected: str) -> None:
        self.mimic = mimic
        self.master = master
        super().__init__('joints', list(joints), expected)


class AmbiguousChainError(InvalidParameterError):
    """No joints were chosen and the robot's tree branches into several arm chains.

    Attributes:
        chains: (joints, from link, to link) of each serial chain of the tree.
    """

    def __init__(self, source: str, chains: Iterable[tuple[list[str], str, str]],
                 expected: str) -> None:
        self.source = source
        self.chains = list(chains)
        super().__init__('joints', [], expected)
