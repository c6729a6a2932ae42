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

"""A push while the arm moves, simulated with the core: the external-torque estimates.

``dynamics_plot --scenario push`` draws it (no ROS needed). The plant is the robot's
forward dynamics (Pinocchio's ABA) with the model's friction, integrated by RK4 at
``rate`` under a continuous PD + gravity controller, inertia-weighted,

    tau = g(q) + B(q) (w^2 (q_d - q) + 2 w (qd_d - qd)),

that tracks a smooth :class:`~manip_dynamics.tools.demo_motion.SinusoidTrajectory`, so
the arm accelerates all the time; between the ``pushes`` stamps the end effector exerts
``wrench`` h_e (base axes) on the environment. The "measured" torque of a sample is the
commanded torque at its stamp. From the samples alone (stamp, qd, tau_meas and the model's
terms) :func:`estimate` runs what ``dynamics_node`` runs: the momentum observer, the
inverse-dynamics residual with qdd = 0 (``acceleration_source: zero``), and the contact
detector on the observer's estimate. The truth is J(q)^T h_e of the plant.
"""

import math
import os

import numpy as np

from manip_dynamics.core.contact import ContactDetector
from manip_dynamics.core.estimation import external_torques
from manip_dynamics.core.observer import MomentumObserver
from manip_dynamics.tools.demo_motion import SAMPLE_WRENCH
from manip_dynamics.tools.demo_motion import SinusoidTrajectory
from manip_dynamics.tools.figures import finish_grid
from manip_dynamics.tools.figures import joint_grid

#: Default push: (on, off) stamps [s].
PUSHES = ((1.0, 2.0),)
#: Default contact threshold per joint [N·m].
THRESHOLD = 2.0
#: Default observer gain K_O [1/s] (the node's default).
GAIN = 50.0
#: Bandwidth of the tracking controller [rad/s].
BANDWIDTH = 20.0


def default_trajectory(model):
    """Return the tracked motion: within the limits, up to ~25 rad/s^2 on a Panda."""
    return SinusoidTrajectory.from_model(model, max_amplitude=0.6, frequency=0.3)


def simulate(model, friction=None, duration=3.0, rate=1000.0, pushes=PUSHES,
             wrench=SAMPLE_WRENCH, trajectory=None, bandwidth=BANDWIDTH, known=None):
    """Integrate the pushed, moving plant; return its samples.

    Args:
        model: The :class:`~manip_dynamics.core.model.DynamicsModel` (plant and model).
        friction: The plant's :class:`~manip_dynamics.core.friction.Friction` (or None).
        duration: Simulated time [s].
        rate: Sample and integration rate [Hz].
        pushes: (on, off) stamps [s] between which the end effector exerts ``wrench``.
        wrench: h_e [N, N·m] in base axes, at the end-effector origin.
        trajectory: The tracked motion (default :func:`default_trajectory`).
        bandwidth: Controller bandwidth w [rad/s].
        known: A wrench h_known [N, N·m] (base axes) the end effector exerts all along,
            one the estimator is told about (``~/external_wrench``), or None.

    Returns:
        dict: ``t`` (N,) [s]; ``q``, ``qd``, ``qdd``, ``tau`` (the measured torque),
        ``true`` (J^T h_e of the push alone) and ``known`` (J^T h_known) as N x n
        arrays; ``pushing`` (N,) bools; ``joint_names``.
    """
    trajectory = trajectory or default_trajectory(model)
    dt = 1.0 / rate
    steps = int(round(duration * rate))
    n = model.n
    h = np.asarray(wrench, dtype=float)
    h_known = np.zeros(6) if known is None else np.asarray(known, dtype=float)
    run = {key: np.zeros((steps, n)) for key in ('q', 'qd', 'qdd', 'tau', 'true', 'known')}
    run['t'] = dt * np.arange(steps)
    run['pushing'] = np.array([any(on <= t < off for on, off in pushes) for t in run['t']])
    w2, w1 = bandwidth ** 2, 2.0 * bandwidth

    def control(t, q, qd):
        q_d, qd_d, _ = trajectory.sample(t)
        return model.gravity_torques(q) + model.inertia(q) @ (w2 * (q_d - q) + w1 * (qd_d - qd))

    def rate_of(t, q, qd, h_now):
        return qd, model.forward_dynamics(q, qd, control(t, q, qd), h_now, None, friction)

    q, qd, _ = trajectory.sample(0.0)
    for k in range(steps):
        t = run['t'][k]
        h_now = h + h_known if run['pushing'][k] else h_known
        k1 = rate_of(t, q, qd, h_now)
        run['q'][k], run['qd'][k], run['qdd'][k] = q, qd, k1[1]
        run['tau'][k] = control(t, q, qd)
        J = model.jacobian(q)
        run['known'][k] = J.T @ h_known
        if run['pushing'][k]:
            run['true'][k] = J.T @ h
        k2 = rate_of(t + dt / 2, q + dt / 2 * k1[0], qd + dt / 2 * k1[1], h_now)
        k3 = rate_of(t + dt / 2, q + dt / 2 * k2[0], qd + dt / 2 * k2[1], h_now)
        k4 = rate_of(t + dt, q + dt * k3[0], qd + dt * k3[1], h_now)
        q = q + dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        qd = qd + dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
    run['joint_names'] = list(model.joint_names)
    return run


def estimate(model, plant, friction=None, gain=GAIN, thresholds=THRESHOLD,
             release_ratio=0.5):
    """Run the node's estimators on the plant's samples; return their per-sample results.

    Args:
        model: The model (as given to :func:`simulate`).
        plant: The dict :func:`simulate` returns.
        friction: The friction the model knows (the plant's, for an exact model).
        gain: Observer gain K_O [1/s].
        thresholds: Contact threshold per joint [N·m] (a number for every joint).
        release_ratio: The detector's release ratio.

    Returns:
        dict: ``observer``, ``qdd_zero`` (N x n) [N·m] and ``contact`` (N,) bools.
    """
    n = model.n
    observer = MomentumObserver(n, gain)
    detector = ContactDetector(np.broadcast_to(np.asarray(thresholds, dtype=float), (n,)),
                               release_ratio, names=model.joint_names)
    steps = plant['t'].size
    out = {'observer': np.zeros((steps, n)), 'qdd_zero': np.zeros((steps, n)),
           'contact': np.zeros(steps, dtype=bool)}
    for k in range(steps):
        terms = model.compute(plant['q'][k], plant['qd'][k], friction=friction)
        observer.update(plant['t'][k], plant['qd'][k], plant['tau'][k], terms.B, terms.C,
                        terms.g, terms.friction, out=out['observer'][k])
        external_torques(plant['tau'][k], terms, out=out['qdd_zero'][k])
        out['contact'][k] = detector.update(out['observer'][k], t=plant['t'][k])
    out['onsets'] = detector.onset_count
    return out


def push_data(model, friction=None, duration=3.0, rate=1000.0, pushes=PUSHES,
              wrench=SAMPLE_WRENCH, gain=GAIN, thresholds=THRESHOLD):
    """Simulate and estimate; return one dict for :func:`make_figure`."""
    data = simulate(model, friction, duration, rate, pushes, wrench)
    data.update(estimate(model, data, friction, gain, thresholds))
    data.update(source=model.source, gain=gain, rate=rate, pushes=tuple(pushes),
                wrench=tuple(float(v) for v in wrench),
                thresholds=np.broadcast_to(np.asarray(thresholds, dtype=float),
                                           (model.n,)).copy())
    return data


#: The estimate lines: (data key, label, colour, width).
LINES = (
    ('true', 'true J^T h_e', 'black', 2.2),
    ('observer', 'momentum observer', 'tab:blue', 1.2),
    ('qdd_zero', 'inverse dynamics, qdd = 0', 'tab:orange', 1.0),
)


def _spans(t, flags):
    """Return (start, stop) stamps of the runs of True in ``flags``."""
    edges = np.flatnonzero(np.diff(np.r_[0, flags.astype(int), 0]))
    step = t[1] - t[0] if t.size > 1 else 0.0
    return [(t[a], t[b - 1] + step) for a, b in zip(edges[::2], edges[1::2])]


def make_figure(data):
    """Draw, per joint, the true external torque, the two estimates and the contact flag."""
    names = data['joint_names']
    n = len(names)
    t = data['t']
    fig, axes, columns = joint_grid(n, 2.3, 1.0)
    contact = _spans(t, data['contact'])
    for i, name in enumerate(names):
        ax = axes[i]
        for start, stop in contact:
            ax.axvspan(start, stop, color='tab:red', alpha=0.12, linewidth=0)
        for key, label, colour, width in LINES:
            ax.plot(t, data[key][:, i], color=colour, linewidth=width, label=label)
        ax.axhline(0.0, color='0.7', linewidth=0.6, zorder=0)
        for sign in (1.0, -1.0):
            ax.axhline(sign * data['thresholds'][i], color='tab:red', linewidth=0.6,
                       linestyle=':')
        ax.set_title(name, fontsize=10)
        ax.set_ylabel('tau_ext [N·m]')
        ax.grid(True, linewidth=0.3)
    flags = axes[n]
    flags.step(t, data['pushing'].astype(float), where='post', color='black', linewidth=1.6,
               label='pushing')
    flags.step(t, 0.9 * data['contact'], where='post', color='tab:red', linewidth=1.4,
               label='~/contact')
    flags.set_yticks([0.0, 1.0], ['off', 'on'])
    flags.set_title('push and contact flag', fontsize=10)
    flags.legend(loc='upper right', fontsize=8)
    flags.grid(True, linewidth=0.3)
    finish_grid(axes, n, columns)
    handles, labels = axes[0].get_legend_handles_labels()
    handles.append(axes[0].axhline(math.nan, color='tab:red', linewidth=0.6, linestyle=':'))
    labels.append('contact threshold (red band: in contact)')
    fig.legend(handles, labels, loc='outside lower center', ncols=len(labels), fontsize=9)
    on, off = data['pushes'][0]
    fig.suptitle(f'Push while moving, {data["source"]}: h_e = {list(data["wrench"])} '
                 f'(base axes) from {on:g} to {off:g} s; K_O = {data["gain"]:g} 1/s, '
                 f'{data["rate"]:g} Hz', fontsize=11)
    return fig


def write_png(data, output):
    """Draw :func:`make_figure` into the PNG file ``output``."""
    directory = os.path.dirname(os.path.abspath(output))
    os.makedirs(directory, exist_ok=True)
    make_figure(data).savefig(output, format='png')
