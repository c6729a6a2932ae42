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

"""The node's latched inputs: the last valid ~/external_wrench and ~/reference_acceleration.

A latch validates each message against the served model and keeps the last valid one
for the samples that follow; an invalid message is rejected (counted, with a reason the
node logs) and the previous value stays. A latched value belongs to the model it was
resolved for (frame ids, joint order): after a model swap it is not used again. A wrench
that has expired (older than ``wrench_timeout``) is dropped for good: raising the timeout
later does not bring it back. A reference acceleration older than ``reference_timeout`` is
not applied (the hot path then takes qdd = 0 and says so).
"""

from typing import Optional
from typing import TYPE_CHECKING
from typing import Union

import numpy as np
from numpy.typing import NDArray

from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.errors import SampleError

if TYPE_CHECKING:
    from geometry_msgs.msg import WrenchStamped
    from trajectory_msgs.msg import JointTrajectory

    from manip_dynamics.node.served_model import ServedModel

#: A latched wrench: (h_e [N, N·m] in its frame's axes, that frame's Pinocchio id).
Wrench = tuple[NDArray[np.float64], int]


class Rejection(DynamicsError):
    """An input message was rejected.

    Args:
        key: The kind of fault (one throttled warning per kind).
        text: What is wrong.
    """

    def __init__(self, key: str, text: str) -> None:
        self.key = key
        super().__init__(text)


class WrenchLatch:
    """The last valid ~/external_wrench: h_e in its frame's axes, and when it arrived.

    Attributes:
        rejected: Messages rejected so far.
        received_at: Monotonic time the latched wrench arrived [s], or None.
    """

    topic = 'external_wrench'

    def __init__(self) -> None:
        self.rejected = 0
        self.received_at: Optional[float] = None
        self._wrench: Optional[Wrench] = None
        self._served: Optional['ServedModel'] = None

    def receive(self, msg: 'WrenchStamped', served: 'ServedModel', now: float) -> None:
        """Latch a WrenchStamped for ``served``; raise :class:`Rejection` if invalid."""
        frame = msg.header.frame_id
        fid = served.frame_ids.get(frame)
        if fid is None:
            if not frame:
                self.rejected += 1
                raise Rejection('wrench_frame_empty', 'empty header.frame_id; give the frame '
                                f'whose axes it is in, e.g. {served.model.base_frame}')
            try:
                fid = served.model.frame_id(frame, 'external_wrench header.frame_id')
            except DynamicsError as err:
                self.rejected += 1
                raise Rejection('wrench_frame_unknown', str(err)) from err
            served.frame_ids[frame] = fid
        f, m = msg.wrench.force, msg.wrench.torque
        h = np.array((f.x, f.y, f.z, m.x, m.y, m.z))
        if not np.isfinite(h).all():
            self.rejected += 1
            raise Rejection('wrench_non_finite', 'non-finite component')
        self._wrench = (h, fid)
        self._served = served
        self.received_at = now

    def current(self, served: 'ServedModel', now: float,
                timeout: float) -> Union[Wrench, tuple[None, None]]:
        """Return (h_e, frame id) to apply to a sample of ``served`` now, or (None, None).

        Args:
            served: The served model of the sample.
            now: Monotonic time [s].
            timeout: ``wrench_timeout`` [s]; 0 means a wrench never expires.
        """
        if self._wrench is None or self._served is not served or self.received_at is None:
            return None, None
        if timeout == 0.0 or now - self.received_at <= timeout:
            return self._wrench
        self._wrench = None  # expired: a fact about this message, whatever the timeout later
        return None, None

    def expire(self, now: float, timeout: float) -> None:
        """Drop the latched wrench if it is older than ``timeout`` (0: never) now."""
        if self._wrench is not None and self.received_at is not None and timeout != 0.0 and \
                now - self.received_at > timeout:
            self._wrench = None


class ReferenceLatch:
    """The last valid ~/reference_acceleration, in the served model's joint order.

    Attributes:
        rejected: Messages rejected so far.
        received_at: Monotonic time the latched reference arrived [s], or None.
    """

    topic = 'reference_acceleration'

    def __init__(self) -> None:
        self.rejected = 0
        self.received_at: Optional[float] = None
        self._qdd: Optional[NDArray[np.float64]] = None
        self._served: Optional['ServedModel'] = None

    def receive(self, msg: 'JointTrajectory', served: 'ServedModel', now: float) -> None:
        """Latch a JointTrajectory's first point's accelerations; raise Rejection if invalid."""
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
            self.rejected += 1
            raise Rejection('reference', str(err)) from err
        self._qdd = qdd
        self._served = served
        self.received_at = now

    def current(self, served: 'ServedModel', now: float,
                timeout: float) -> Optional[NDArray[np.float64]]:
        """Return the latched qdd for a sample of ``served`` now, or None if there is none.

        Args:
            served: The served model of the sample.
            now: Monotonic time [s].
            timeout: ``reference_timeout`` [s]; 0 means a reference never expires.
        """
        if self._qdd is None or self._served is not served or self.received_at is None:
            return None
        if timeout == 0.0 or now - self.received_at <= timeout:
            return self._qdd
        return None

    def age(self, now: float) -> Optional[float]:
        """Return how long ago the latched reference arrived [s], or None if never."""
        return None if self.received_at is None else now - self.received_at
