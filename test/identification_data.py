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


"""Bags of a simulated arm for the identification tests, and what the truth predicts.

The arm is :class:`manip_dynamics.demo.simulated_arm.SimulatedArm` (the Panda of
config/panda.yaml with perturbed inertials and unknown friction, with sensor noise);
the motion a finite Fourier series scaled to the limits (no optimisation, so that a
bag takes a second to write).
"""

import functools
import os

import numpy as np

from manip_dynamics.demo.simulated_arm import SimulatedArm
from manip_dynamics.demo.simulated_arm import write_bag
from manip_dynamics.identification import excitation
from manip_dynamics.node.config import load_config

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PANDA = os.path.join(REPO, 'config', 'panda.yaml')
FINGERS = {'panda_finger_joint1': 0.04, 'panda_finger_joint2': 0.04}


@functools.lru_cache(maxsize=None)
def arm(seed=1, config=PANDA, noise=True):
    """Return the simulated arm of a seed (cached)."""
    from manip_dynamics.demo.simulated_arm import NO_NOISE
    from manip_dynamics.demo.simulated_arm import SensorNoise

    return SimulatedArm([config], seed=seed, noise=SensorNoise() if noise else NO_NOISE)


@functools.lru_cache(maxsize=None)
def motion(config=PANDA, seed=3, period=10.0, periods=3):
    """Return a Fourier excitation within the config's limits, starting at rest."""
    model = load_config([config]).model
    limits = excitation.limits_of(model)
    q0 = np.where(np.isfinite(limits.lower + limits.upper), 0.5 * (limits.lower + limits.upper),
                  0.0)
    basis = excitation.rest_basis(excitation.HARMONICS)
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((model.n, basis[0].shape[1])) @ basis[0].T
    b = rng.standard_normal((model.n, basis[1].shape[1])) @ basis[1].T
    trajectory = excitation.FourierTrajectory(q0, a, b, period, periods)
    return excitation.fit_limits(trajectory, limits)


def bag(path, seed=1, duration=30.0, rate=500.0, noise=True, motion_seed=3, **options):
    """Write the simulated arm's bag along :func:`motion`; return its path."""
    write_bag(arm(seed, noise=noise), motion(seed=motion_seed), str(path), rate, duration,
              seed=seed + 50 + motion_seed, **options)
    return str(path)


def held_out_motion(model, duration=8.0, rate=100.0):
    """Return (q, qd, qdd) of a motion unlike the excitation (sinusoids), exactly."""
    from manip_dynamics.tools.demo_motion import SinusoidTrajectory

    trajectory = SinusoidTrajectory.from_model(model, fill=0.5, max_amplitude=0.8,
                                               frequency=0.15)
    return trajectory.sample(np.arange(0.0, duration, 1.0 / rate))


def torques(model, friction, q, qd, qdd):
    """Return the model's tau along states, by the node's own route (compute)."""
    return np.array([model.compute(q[k], qd[k], qdd[k], friction=friction).tau
                     for k in range(q.shape[0])])


def relative_error(tau, reference):
    """Return |tau - reference|_F / |reference|_F."""
    return float(np.linalg.norm(tau - reference) / np.linalg.norm(reference))
