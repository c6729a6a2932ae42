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


"""Matching joints by name between a message and the model.

Messages (sensor_msgs/JointState, trajectory_msgs/JointTrajectory) list
joints in any order and may carry extra joints. :class:`NameIndex` turns a
message's name list into an index array that gathers the model's joints, in
model order, from the message's arrays. The last name list is cached: a
driver sends the same list every time, so the common case costs one list
comparison and no Python loop. A message with none of the joints (a gripper
publishing its own joint states on the same topic, as real robots do) is told
apart from one that lacks some: the first is foreign and ignored, the second is
an error.
"""

from typing import Optional
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from manip_dynamics.core.errors import ForeignSampleError
from manip_dynamics.core.errors import MissingJointError


class NameIndex:
    """Gather a fixed list of joints from messages that name theirs.

    Args:
        joints: The joint names wanted, in output order.
        what: What the messages are, for error messages.
        strict: Refuse messages that name joints besides the wanted ones (references
            must not name joints the model does not have); joint_states may carry any.
    """

    __slots__ = ('joints', 'what', 'strict', '_wanted', '_last_names', '_last_index',
                 '_foreign')

    #: Name lists without any wanted joint remembered, so they are ignored cheaply.
    FOREIGN_KEPT = 4

    def __init__(self, joints: Sequence[str], what: str = 'message',
                 strict: bool = False) -> None:
        self.joints = tuple(joints)
        self.what = what
        self.strict = strict
        self._wanted = frozenset(self.joints)
        self._last_names: Optional[list[str]] = None
        self._last_index: Optional[NDArray[np.intp]] = None
        self._foreign: list[list[str]] = []

    def lookup(self, names: Sequence[str]) -> NDArray[np.intp]:
        """Return index array idx such that values[idx] are the joints' values.

        Raises:
            ForeignSampleError: the message has none of the wanted joints (a gripper's or
                another arm's joint states on the same topic).
            MissingJointError: it has some but not all, names one twice, or (strict)
                names a joint that is not wanted.
        """
        if self._last_index is not None and names == self._last_names:
            return self._last_index
        if names in self._foreign:
            raise ForeignSampleError(self.what)
        position: dict[str, int] = {}
        duplicate: list[str] = []
        for i, name in enumerate(names):
            if name in position and name in self._wanted:
                duplicate.append(name)
            position.setdefault(name, i)
        missing = [j for j in self.joints if j not in position]
        unknown = [n for n in position if n not in self._wanted] if self.strict else []
        if len(missing) == len(self.joints) and not self.strict:
            self._foreign = [list(names)] + self._foreign[:self.FOREIGN_KEPT - 1]
            raise ForeignSampleError(self.what)
        if missing or duplicate or unknown:
            raise MissingJointError(self.what, missing, sorted(set(duplicate)), unknown)
        index = np.fromiter((position[j] for j in self.joints), dtype=np.intp,
                            count=len(self.joints))
        index.flags.writeable = False
        self._last_names = list(names)
        self._last_index = index
        return index
