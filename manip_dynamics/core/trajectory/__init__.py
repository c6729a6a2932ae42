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

"""Planned trajectories: their efforts, whether they fit the limits, a retiming that does.

* :mod:`~manip_dynamics.core.trajectory.points`: a trajectory checked and put in the
  model's joint order; the uniform stretch.
* :mod:`~manip_dynamics.core.trajectory.efforts`: tau at every point in batches, split by
  how each part scales with a stretch.
* :mod:`~manip_dynamics.core.trajectory.fit`: the check against the effort limits and
  the smallest safe uniform stretch (time_scale).
* :mod:`~manip_dynamics.core.trajectory.retiming`: the time-optimal retiming (TOPP-RA).
* :mod:`~manip_dynamics.core.trajectory.assessment`: all of it for one trajectory.
"""
