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

"""A PD-controlled Panda carrying a payload: it arrives at each pose and settles there.

Unlike test/payload_poses.py, whose arm stands perfectly still the moment it arrives,
this arm is a plant under feedback, as a real one is:

* the plant: the Panda's forward dynamics (DynamicsModel.forward_dynamics, ABA) with the
  payload welded by set_payload and a reflected motor inertia per joint (``armature``),
  integrated at 1 kHz (semi-implicit Euler, the torque held over each step);
* the controller, at 1 kHz: tau = K_p (q_ref - q_m) + K_d (qd_ref - qd_m) + g_bare(q_m)
  from the measured q_m, qd_m, with the gravity of the arm without the payload (the
  controller does not know it); K_p, K_d make each joint critically damped at
  :data:`BANDWIDTH` for its :data:`TYPICAL_INERTIA`. The reference moves between poses on a
  cosine path and then holds: after it arrives the arm needs 0.4-0.5 s to get below
  0.02 rad/s, and its velocity keeps decaying after that;
* what joint_states carry: q_m and qd_m (encoder and velocity noise) and, as efforts,
  the motor torques the PD law applies plus measurement noise.

The model an estimator is given is the bare arm with the same armature (a configured
``armature``), so that the payload is all it lacks. :func:`estimator_samples` turns a
tour into what dynamics_node's payload feed hands the estimator: 10 ms averages and
their inverse-dynamics residuals (acceleration_source zero).

Run as a script, it estimates the payload over several seeds and hold durations and
prints the errors (the figures of doc/payload.md)::

    python test/payload_pd_arm.py --seeds 12 --holds 1.0 1.2 2.0
"""

import argparse
import dataclasses
import math
import os
import sys

import numpy as np

from manip_dynamics import DynamicsModel
from manip_dynamics.core.payload_estimation import PayloadEstimator

#: Reflected motor inertia per joint of the plant [kg·m^2].
ARMATURE = (0.3, 0.3, 0.3, 0.3, 0.1, 0.1, 0.1)
#: Closed-loop bandwidth of each joint [rad/s], critically damped.
BANDWIDTH = 12.0
#: The inertia each joint's gains are tuned for [kg·m^2]: about B's diagonal, armature
#: and payload included, over the poses of payload_poses.SIX_POSES.
TYPICAL_INERTIA = (1.8, 2.9, 2.1, 1.6, 0.17, 0.21, 0.11)
RATE = 1000.0


def bare_panda():
    """Return the Panda without the payload, with the plant's armature (the model to use)."""
    model = DynamicsModel.from_robot_name('panda')
    model.armature = ARMATURE
    return model


@dataclasses.dataclass
class Run:
    """The joint_states of one tour, at :data:`RATE`.

    Attributes:
        t: Stamps [s] (N).
        q, qd, effort: What joint_states carry (N x 7).
        qd_true: The plant's velocity (N x 7).
        arrivals: Stamps at which the reference arrives at each pose [s].
        hold: How long the reference holds each pose [s].
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    effort: np.ndarray
    qd_true: np.ndarray
    arrivals: list
    hold: float

    def settling_times(self, tol):
        """Return, per pose, the time after arrival until |qd_true| stays <= tol [s]."""
        times = []
        for start in self.arrivals:
            held = (self.t >= start) & (self.t < start + self.hold)
            fast = np.flatnonzero(np.abs(self.qd_true[held]).max(axis=1) > tol)
            times.append(0.0 if fast.size == 0 else self.t[held][fast[-1]] - start + 1 / RATE)
        return times

    def averages(self, period):
        """Return (t, q, qd, effort) averaged over each ``period`` s.

        dynamics_node's payload feed averages its samples likewise before the estimator
        sees them.
        """
        size = int(round(period * RATE))
        count = self.t.size // size

        def mean(x):
            return x[:count * size].reshape(count, size, *x.shape[1:]).mean(axis=1)
        return mean(self.t), mean(self.q), mean(self.qd), mean(self.effort)


class PDPanda:
    """The PD-controlled Panda with a payload (see the module doc).

    Args:
        mass, com, inertia: The payload, welded to panda_hand [kg, m, kg·m^2].
        seed: Seed of the noise.
        q_noise, qd_noise, effort_noise: Standard deviations of the measurement noise
            [rad, rad/s, N·m] per 1 kHz sample.
    """

    def __init__(self, mass, com, inertia, seed=0, q_noise=1e-5, qd_noise=1e-3,
                 effort_noise=0.02):
        self.plant = bare_panda()
        self.plant.set_payload(mass, com, inertia)
        self.controller = bare_panda()
        self.K_p = BANDWIDTH ** 2 * np.array(TYPICAL_INERTIA)
        self.K_d = 2.0 * BANDWIDTH * np.array(TYPICAL_INERTIA)
        self.rng = np.random.default_rng(seed)
        self.q_noise, self.qd_noise, self.effort_noise = q_noise, qd_noise, effort_noise

    def tour(self, poses, hold, move=1.0):
        """Start at rest at the first pose; hold each pose ``hold`` s, move ``move`` s between.

        Returns:
            A :class:`Run`.
        """
        poses = [np.asarray(p, dtype=float) for p in poses]
        n = len(poses[0])
        q, qd = poses[0].copy(), np.zeros(n)
        references = []  # (q_ref, qd_ref) per control period
        arrivals = []
        for k, pose in enumerate(poses):
            if k:
                steps = int(round(move * RATE))
                dq = pose - poses[k - 1]
                for i in range(steps):
                    s = i / steps
                    references.append((poses[k - 1] + dq * 0.5 * (1.0 - math.cos(math.pi * s)),
                                       dq * 0.5 * math.pi / move * math.sin(math.pi * s)))
            arrivals.append(len(references) / RATE)
            references += [(pose, np.zeros(n))] * int(round(hold * RATE))
        count = len(references)
        out = {key: np.empty((count, n)) for key in ('q', 'qd', 'effort', 'qd_true')}
        h = 1.0 / RATE
        rng = self.rng
        for k, (q_ref, qd_ref) in enumerate(references):
            q_m = q + rng.normal(0.0, self.q_noise, n)
            qd_m = qd + rng.normal(0.0, self.qd_noise, n)
            tau = (self.K_p * (q_ref - q_m) + self.K_d * (qd_ref - qd_m)
                   + self.controller.gravity_torques(q_m))
            out['q'][k], out['qd'][k], out['qd_true'][k] = q_m, qd_m, qd
            out['effort'][k] = tau + rng.normal(0.0, self.effort_noise, n)
            qd = qd + h * self.plant.forward_dynamics(q, qd, tau)
            q = q + h * qd
        return Run(t=np.arange(count) / RATE, arrivals=arrivals, hold=hold, **out)


#: The payload of the tests and the sweep: mass [kg], CoM [m], inertia [kg·m^2].
PAYLOAD = (1.2, (0.02, -0.01, 0.08), (0.004, 0.0, 0.0, 0.004, 0.0, 0.002))
FEED_PERIOD = 0.01


def estimator_samples(run, model):
    """Return (t, q, qd, tau_ext) of the 10 ms averages of a run, tau_ext of ``model``."""
    t, q, qd, effort = run.averages(FEED_PERIOD)
    residual = np.array([effort[k] - model.compute(q[k], qd[k]).tau for k in range(t.size)])
    return t, q, qd, residual


def sweep(seeds, holds, estimator=PayloadEstimator):
    """Estimate the payload of SIX_POSES tours; return {hold: [(poses, mass err, com err)]}.

    Errors are relative for the mass, the largest component's in metres for the CoM,
    None when the estimate is refused.
    """
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from payload_poses import SIX_POSES

    mass, com, _ = PAYLOAD
    model = bare_panda()
    found = {hold: [] for hold in holds}
    for seed in range(seeds):
        for hold in holds:
            t, q, qd, residual = estimator_samples(
                PDPanda(*PAYLOAD, seed=seed).tour(SIX_POSES, hold), model)
            fitted = estimator(model)
            for k in range(t.size):
                fitted.add(t[k], q[k], qd[k], residual[k])
            result = fitted.estimate()
            if result.success:
                found[hold].append((result.poses, abs(result.mass - mass) / mass,
                                    float(np.max(np.abs(np.subtract(result.com, com))))))
            else:
                found[hold].append((result.poses, None, None))
    return found


def main(argv=None):
    """Print the sweep as a Markdown table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seeds', type=int, default=12)
    parser.add_argument('--holds', type=float, nargs='+', default=[1.0, 1.2, 2.0])
    args = parser.parse_args(argv)
    print('| hold [s] | estimates | poses fitted | mass error max (median) | '
          'CoM error max (median) |')
    print('|---|---|---|---|---|')
    for hold, rows in sweep(args.seeds, args.holds).items():
        ok = [row for row in rows if row[1] is not None]
        poses = '/'.join(str(p) for p in sorted({row[0] for row in rows}))
        line = f'| {hold:g} | {len(ok)} of {len(rows)} | {poses} |'
        if ok:
            m = sorted(row[1] for row in ok)
            c = sorted(row[2] for row in ok)
            line += (f' {100 * m[-1]:.3f} % ({100 * m[len(m) // 2]:.3f} %) |'
                     f' {1e3 * c[-1]:.3f} mm ({1e3 * c[len(c) // 2]:.3f} mm) |')
        else:
            line += ' — | — |'
        print(line)


if __name__ == '__main__':
    main()
