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

"""The registry behind ~/reset_estimator: every component, in order, failures named."""

import pytest

from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.node.resets import Resets


def test_every_registered_component_resets_in_order():
    """Each callback runs once; the answer lists what each one reset."""
    calls = []
    resets = Resets()
    resets.register('external torques', lambda: calls.append('a') or 'observer restarts')
    resets.register('payload estimate', lambda: calls.append('b') or 'window cleared')
    assert resets.names == ('external torques', 'payload estimate')
    assert resets.reset() == (True, 'external torques: observer restarts; '
                                    'payload estimate: window cleared')
    assert calls == ['a', 'b']


def test_a_failure_is_named_and_the_others_still_reset():
    """A callback that raises makes success False, names it, and does not stop the rest."""
    def broken():
        raise DynamicsError('no model')
    resets = Resets()
    resets.register('broken', broken)
    resets.register('fine', lambda: 'done')
    success, message = resets.reset()
    assert not success
    assert message == 'fine: done; broken: not reset (DynamicsError: no model)'


def test_nothing_to_reset_and_duplicate_names():
    """Callbacks with nothing to reset give success False; a name registers once."""
    resets = Resets()
    assert resets.reset() == (False, 'nothing reset: no estimator registered')
    resets.register('external torques', lambda: None)
    success, message = resets.reset()
    assert not success and 'external torques had nothing to reset' in message
    with pytest.raises(ValueError, match='already registered'):
        resets.register('external torques', lambda: 'x')
