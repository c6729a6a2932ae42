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

"""What ``~/reset_estimator`` resets: every estimator of the node that registered, in turn.

A component that estimates something from the stream (the external torques; a payload
estimate, ...) registers a callback with :meth:`Resets.register`; the service calls each
in registration order and answers with what each one reset. Free of ROS: the node wires
the std_srvs/Trigger service to :meth:`Resets.reset`.
"""

from typing import Callable
from typing import Optional


class Resets:
    """The reset callbacks behind ``~/reset_estimator``.

    A callback takes no argument and returns a short phrase saying what it reset (e.g.
    'momentum observer restarts at the next sample'), or None when it has nothing to
    reset right now (it is then left out of the answer). It runs between two samples
    (on the node's executor). An exception means it could not reset: the answer names it
    and success is False; the other callbacks still run.
    """

    def __init__(self) -> None:
        self._callbacks: list[tuple[str, Callable[[], Optional[str]]]] = []

    @property
    def names(self) -> tuple[str, ...]:
        """The registered names, in call order."""
        return tuple(name for name, _ in self._callbacks)

    def register(self, name: str, callback: Callable[[], Optional[str]]) -> None:
        """Add ``callback`` under ``name`` (the answer's label for it), called last.

        Raises:
            ValueError: ``name`` is already registered.
        """
        if name in self.names:
            raise ValueError(f'reset callback {name!r} is already registered')
        self._callbacks.append((name, callback))

    def reset(self) -> tuple[bool, str]:
        """Run every callback; return (success, message) for the Trigger response.

        success is True when at least one component reset and none failed; message is
        'name: phrase; name: phrase ...' (or why nothing was reset).
        """
        done: list[str] = []
        failed: list[str] = []
        for name, callback in self._callbacks:
            try:
                phrase = callback()
            except Exception as err:  # noqa: B902 - one failing component must not stop the rest
                failed.append(f'{name}: not reset ({type(err).__name__}: {err})')
                continue
            if phrase:
                done.append(f'{name}: {phrase}')
        if not done and not failed:
            if not self._callbacks:
                return False, 'nothing reset: no estimator registered'
            return False, (f'nothing reset: {", ".join(self.names)} had nothing to reset '
                           '(no model loaded yet?)')
        return not failed and bool(done), '; '.join(done + failed)
