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


"""What identification refuses: one error type, whose message says what to do."""

from manip_dynamics.core.errors import DynamicsError


class IdentificationError(DynamicsError):
    """The input cannot be identified, or no usable result was reached.

    The message is one line a user can act on: what is wrong with the bag, the
    configuration or the motion, and what to record or change.

    Attributes:
        input_error: True for a problem of the input (bag, topic, joints, motion),
            False for a fit that failed on usable input.
    """

    def __init__(self, message: str, input_error: bool = True):
        self.input_error = input_error
        super().__init__(message)
