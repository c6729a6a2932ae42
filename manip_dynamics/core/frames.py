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

"""The frames of a model by name: what a wrench's ``frame_id`` or a Jacobian may name."""

from typing import Optional
from typing import Union

import numpy as np
import pinocchio as pin

from manip_dynamics.core.errors import UnknownFrameError

#: A frame of the model, by name or by Pinocchio frame id.
Frame = Union[str, int]


class FrameIndex:
    """Frame names -> Pinocchio frame ids of one model, with the base frame's.

    Args:
        model: The Pinocchio model.
        base_frame: Name of the base frame (the URDF root link).

    Attributes:
        names: Every frame name (links, joints, fixed frames), in Pinocchio's order.
        base_aligned: Ids of the frames fixed to the base with the base's orientation
            (a wrench given in their axes needs no rotation).
    """

    def __init__(self, model: pin.Model, base_frame: str) -> None:
        self._ids = {f.name: i for i, f in enumerate(model.frames)}
        self._count = len(model.frames)
        self._base = self._ids[base_frame]
        self.names = tuple(self._ids)
        self.base_aligned = frozenset(
            i for i, f in enumerate(model.frames)
            if f.parentJoint == 0 and np.allclose(f.placement.rotation, np.eye(3)))

    def id(self, name: Frame, what: str = 'frame') -> int:
        """Return the id of a frame given by name (or id); raise UnknownFrameError."""
        if isinstance(name, (int, np.integer)) and 0 <= name < self._count:
            return int(name)
        fid = self._ids.get(name)
        if fid is None:
            raise UnknownFrameError(name, self._ids, what)
        return fid

    def wrench_frame(self, frame: Optional[Frame] = None) -> int:
        """Return the id of the frame a wrench's axes are given in (None: the base)."""
        return self._base if frame is None else self.id(frame, 'wrench frame')
