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


"""A simulated arm whose dynamics differ from its URDF: the plant of ``make identify``.

A vendor URDF is not the robot. :class:`SimulatedArm` is a stand-in for the real arm
of a dynamics_node configuration: the same kinematics, joints, gravity and payload, but
link inertials perturbed deterministically from the URDF's (:func:`perturbed_urdf`) and
viscous and Coulomb joint friction the configuration does not know, with the
configuration's sign model. It is built by the node's own params-file reader with the
perturbed URDF as ``robot_description`` and its friction as overrides, so that it is
exactly the model a dynamics_node would serve if it knew the truth. :meth:`measure`
returns what its sensors would report: positions, velocities and joint torques with
white noise.

The perturbation of every link with a mass (seeded, so one seed is one arm):

* mass times a factor uniform in [1 - :data:`MASS_SPREAD`, 1 + :data:`MASS_SPREAD`];
* centre of mass moved by :data:`COM_SHIFT` (0.5 to 2 cm) in a random direction;
* the inertia about the centre of mass changed through its second moments
  Sigma = tr(I)/2 1 - I (the mass distribution's covariance times the mass): each
  principal value of Sigma times a factor uniform in :data:`INERTIA_FACTORS`, then
  I = tr(Sigma) 1 - Sigma. Sigma positive semi-definite is exactly "I positive
  semi-definite and within the triangle inequalities", so the perturbed link is
  physically consistent whenever the URDF's is (an inconsistent link's negative
  principal value is raised to zero first).

Nothing here knows how identification works: the tests identify this arm and compare
with its :attr:`SimulatedArm.truth`.
"""

import dataclasses
from typing import Dict
from typing import Optional
from typing import Sequence
from typing import Tuple
import xml.etree.ElementTree as ElementTree

import numpy as np
import pinocchio as pin

from manip_dynamics.core.limits import effort_limits
from manip_dynamics.node.config import DEFAULT_FQN
from manip_dynamics.node.config import load_config

MASS_SPREAD = 0.3
COM_SHIFT = (0.005, 0.02)
INERTIA_FACTORS = (0.6, 1.6)
DEFAULT_SEED = 1


@dataclasses.dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of the white noise on each measured sample.

    Attributes:
        position: On q [rad or m].
        velocity: On qd [rad/s or m/s].
        effort: On the joint torques [N·m or N].
    """

    position: float = 2e-5
    velocity: float = 1e-3
    effort: float = 0.05


NO_NOISE = SensorNoise(0.0, 0.0, 0.0)


def _floats(text: Optional[str], default: Sequence[float]) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=float)
    return np.array([float(x) for x in text.split()])


def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """Return the rotation of URDF's rpy (fixed axes x, y, z)."""
    cr, sr = np.cos(rpy[0]), np.sin(rpy[0])
    cp, sp = np.cos(rpy[1]), np.sin(rpy[1])
    cy, sy = np.cos(rpy[2]), np.sin(rpy[2])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


INERTIA_KEYS = ('ixx', 'ixy', 'ixz', 'iyy', 'iyz', 'izz')


def perturb_inertial(mass: float, com: np.ndarray, inertia: np.ndarray,
                     rng: np.random.Generator) -> Tuple[float, np.ndarray, np.ndarray]:
    """Return (mass [kg], com [m], inertia about the CoM [kg·m^2]) perturbed (module doc).

    Args:
        mass: The link's mass [kg], > 0.
        com: Its centre of mass in the link frame [m].
        inertia: Its 3x3 inertia about the CoM, in the axes it is given in [kg·m^2].
        rng: The random generator (its state decides the perturbation).
    """
    new_mass = mass * rng.uniform(1.0 - MASS_SPREAD, 1.0 + MASS_SPREAD)
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    new_com = com + rng.uniform(*COM_SHIFT) * direction
    sigma = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    values, vectors = np.linalg.eigh(0.5 * (sigma + sigma.T))
    values = np.maximum(values, 0.0) * rng.uniform(*INERTIA_FACTORS, size=3)
    sigma = (vectors * values) @ vectors.T
    return new_mass, new_com, np.trace(sigma) * np.eye(3) - sigma


def perturbed_urdf(urdf: str, seed: int = DEFAULT_SEED) -> Tuple[str, Dict[str, tuple]]:
    """Return a URDF whose link inertials are perturbed (module doc), and the new values.

    Kinematics, limits and everything but the ``<inertial>`` of links with a mass are
    unchanged. Links are perturbed in URDF order from one generator seeded with
    ``seed``.

    Returns:
        (URDF text, {link: (mass [kg], com [m] in the link frame, inertia about the CoM
        [kg·m^2] in the link frame's axes)}).
    """
    root = ElementTree.fromstring(urdf)
    rng = np.random.default_rng(seed)
    changed = {}
    for link in root.findall('link'):
        inertial = link.find('inertial')
        if inertial is None:
            continue
        mass_element = inertial.find('mass')
        element = inertial.find('inertia')
        if mass_element is None or element is None or \
                float(mass_element.get('value', '0')) <= 0.0:
            continue
        origin = inertial.find('origin')
        if origin is None:
            origin = ElementTree.SubElement(inertial, 'origin')
        com = _floats(origin.get('xyz'), (0.0, 0.0, 0.0))
        rotation = _rpy_matrix(_floats(origin.get('rpy'), (0.0, 0.0, 0.0)))
        ixx, ixy, ixz, iyy, iyz, izz = (float(element.get(k, '0')) for k in INERTIA_KEYS)
        inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        mass, com, inertia = perturb_inertial(float(mass_element.get('value', '0')), com,
                                              inertia, rng)
        mass_element.set('value', repr(float(mass)))
        origin.set('xyz', ' '.join(repr(float(x)) for x in com))
        for key, (i, j) in zip(INERTIA_KEYS, ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))):
            element.set(key, repr(float(inertia[i, j])))
        changed[str(link.get('name'))] = (mass, com, rotation @ inertia @ rotation.T)
    return ElementTree.tostring(root, encoding='unicode'), changed


def joint_friction(limits: np.ndarray,
                   seed: int = DEFAULT_SEED) -> Tuple[np.ndarray, np.ndarray]:
    """Return (viscous [N·m·s/rad], Coulomb [N·m]) per joint, scaled by the effort limits.

    Joints built for larger torques have larger gears and more friction: F_v about
    0.05 + 0.003 tau_max and F_s about 0.1 + 0.006 tau_max, each times a factor uniform
    in [0.5, 1.5] (a joint without a limit counts as 50 N·m).
    """
    rng = np.random.default_rng([seed, 7])
    tau_max = np.where(np.isfinite(limits), limits, 50.0)
    viscous = (0.05 + 0.003 * tau_max) * rng.uniform(0.5, 1.5, size=tau_max.size)
    coulomb = (0.1 + 0.006 * tau_max) * rng.uniform(0.5, 1.5, size=tau_max.size)
    return viscous, coulomb


@dataclasses.dataclass(frozen=True)
class Truth:
    """The simulated arm's true parameters.

    Attributes:
        links: {link: (mass, com, inertia)} of the perturbed links (see
            :func:`perturbed_urdf`).
        viscous: F_v per joint [N·m·s/rad].
        coulomb: F_s per joint [N·m].
        urdf: The perturbed URDF text.
    """

    links: Dict[str, tuple]
    viscous: np.ndarray
    coulomb: np.ndarray
    urdf: str


class SimulatedArm:
    """The arm of a dynamics_node configuration with other inertials and friction.

    Args:
        config: The configuration's params files (in order).
        seed: Chooses the perturbation and the friction (one seed, one arm).
        noise: The sensors' :class:`SensorNoise` (:data:`NO_NOISE` for exact samples).
        fqn: The node name the files' sections are matched against.

    Attributes:
        model: The arm's :class:`~manip_dynamics.core.model.DynamicsModel` (the
            configuration's joints, locked joints, end effector, armature, gravity and
            payload, the perturbed inertials).
        friction: Its :class:`~manip_dynamics.core.friction.Friction` (the
            configuration's sign_epsilon).
        truth: Its :class:`Truth`.
        noise: The sensor noise.
    """

    def __init__(self, config: Sequence[str], seed: int = DEFAULT_SEED,
                 noise: SensorNoise = SensorNoise(), fqn: str = DEFAULT_FQN):
        nominal = load_config(list(config), fqn)
        urdf, links = perturbed_urdf(nominal.model.urdf, seed)
        viscous, coulomb = joint_friction(effort_limits(nominal.model), seed)
        loaded = load_config(list(config), fqn, overrides={
            'robot_description': urdf, 'friction.viscous': viscous.tolist(),
            'friction.coulomb': coulomb.tolist()})
        self.model = loaded.model
        self.friction = loaded.friction
        self.truth = Truth(links, viscous, coulomb, urdf)
        self.noise = noise
        self.seed = seed

    def torques(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Return the arm's joint torques tau [N·m] for N states (arrays N x n).

        tau = B qdd + C qd + F_v qd + F_s sign(qd) + g: the equation of motion of the
        true arm (Pinocchio's RNEA, armature and payload included), in free motion.
        """
        q, qd, qdd = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, qd, qdd))
        coords = self.model.coordinates
        pm, data = self.model.pinocchio_model, self.model.pinocchio_model.createData()
        out = np.empty_like(q)
        for k in range(q.shape[0]):
            out[k] = coords.vec_out(pin.rnea(pm, data, coords.config(q[k]),
                                             coords.to_model(qd[k]), coords.to_model(qdd[k])))
        return out + self.friction.torques(qd)

    def measure(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray,
                rng: np.random.Generator) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return (q, qd, tau) as the sensors report them: with white noise added.

        Args:
            q, qd, tau: The true values (arrays of any matching shape).
            rng: The noise generator.
        """
        noise = self.noise
        return (q + noise.position * rng.standard_normal(np.shape(q)),
                qd + noise.velocity * rng.standard_normal(np.shape(qd)),
                tau + noise.effort * rng.standard_normal(np.shape(tau)))


def write_bag(arm: SimulatedArm, trajectory, path: str, rate: float, duration: float,
              seed: int = 0, storage: str = 'mcap', topic: str = '/joint_states',
              names: Optional[Sequence[str]] = None, extra: Optional[Dict[str, float]] = None,
              other_topics: bool = False, start_ns: int = 1_700_000_000_000_000_000) -> int:
    """Write the bag the arm's driver would record moving along ``trajectory``.

    Samples k = 0, 1, ... at ``rate`` for ``duration`` seconds, stamped start_ns + k / rate,
    each a sensor_msgs/msg/JointState of the measured (noisy) q, qd and tau, written in
    chunks (bounded memory).

    Args:
        arm: The arm.
        trajectory: Anything with ``sample(t) -> (q, qd, qdd)`` for an array of times.
        path: The bag directory to create.
        rate: Sample rate [Hz].
        duration: Length [s].
        seed: Seed of the sensor noise.
        storage: ``'mcap'`` or ``'sqlite3'``.
        topic: The JointState topic.
        names: The order of the joints in the messages (default the model's); joints of
            ``extra`` may be among them.
        extra: Other joints in the messages and their constant position (e.g. fingers).
        other_topics: Also write a second JointState topic (a gripper's) and a
            std_msgs/msg/String topic, which identification must skip.
        start_ns: The first stamp [ns].

    Returns:
        The number of joint states written.
    """
    from manip_dynamics.identification.bag import BagWriter

    rng = np.random.default_rng(seed)
    joints = list(arm.model.joint_names)
    extra = dict(extra or {})
    names = list(names) if names is not None else joints + list(extra)
    where = [names.index(j) for j in joints]
    others = [names.index(j) for j in extra]
    steps = int(round(duration * rate))
    count = 0
    with BagWriter(path, storage) as writer:
        writer.add_topic(topic)
        for a in range(0, steps, 5000):
            k = np.arange(a, min(steps, a + 5000))
            t = k / rate
            q, qd, qdd = (np.atleast_2d(x) for x in trajectory.sample(t))
            q_m, qd_m, tau_m = arm.measure(q, qd, arm.torques(q, qd, qdd), rng)
            full = [np.zeros((k.size, len(names))) for _ in range(3)]
            for array, values in zip(full, (q_m, qd_m, tau_m)):
                array[:, where] = values
            full[0][:, others] = list(extra.values())
            for i in range(k.size):
                stamp = start_ns + int(round(1e9 * k[i] / rate))
                data = writer.joint_state(stamp, names, full[0][i], full[1][i], full[2][i])
                writer.write(topic, stamp + 200_000, data)
                count += 1
                if other_topics and k[i] % 10 == 0:
                    writer.write('/gripper/joint_states', stamp + 300_000, writer.joint_state(
                        stamp, ['finger'], [0.01], [0.0], []))
                    msg = writer.string(f'sample {k[i]}')
                    writer.write('/chatter', stamp + 400_000, msg, 'std_msgs/msg/String')
    return count
