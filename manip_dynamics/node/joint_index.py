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
comparison and no Python loop.
"""

import numpy as np

from manip_dynamics.core.errors import MissingJointError


class NameIndex:
    """Gather a fixed list of joints from messages that name theirs.

    Args:
        joints: The joint names wanted, in output order.
        what: What the messages are, for error messages.
    """

    __slots__ = ('joints', 'what', '_wanted', '_last_names', '_last_index')

    def __init__(self, joints, what='message'):
        self.joints = tuple(joints)
        self.what = what
        self._wanted = frozenset(self.joints)
        self._last_names = None
        self._last_index = None

    def lookup(self, names):
        """Return index array idx such that values[idx] are the joints' values.

        Raises:
            MissingJointError: a wanted joint is absent or a wanted name repeats.
        """
        if names == self._last_names:
            return self._last_index
        position = {}
        duplicate = []
        for i, name in enumerate(names):
            if name in position and name in self._wanted:
                duplicate.append(name)
            position.setdefault(name, i)
        missing = [j for j in self.joints if j not in position]
        if missing or duplicate:
            raise MissingJointError(self.what, missing, sorted(set(duplicate)))
        index = np.fromiter((position[j] for j in self.joints), dtype=np.intp,
                            count=len(self.joints))
        index.flags.writeable = False
        self._last_names = list(names)
        self._last_index = index
        return index
