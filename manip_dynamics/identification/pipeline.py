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


"""The identification of a configuration's arm from a bag, free of ROS: :func:`identify`.

1. The bag's joint states (:mod:`~manip_dynamics.identification.bag`) are filtered,
   differentiated and decimated in a stream (:mod:`~manip_dynamics.identification.signals`).
2. The samples are split by time: the first 80 % fit, the last 20 % are held out (or a
   second bag is the held-out part, ``validate``).
3. The base parameters of the configuration's model come from its structure
   (:mod:`~manip_dynamics.identification.base`); the base regressor of the fitting
   samples is accumulated into per-joint normal equations chunk by chunk and fitted
   by weighted least squares (:mod:`~manip_dynamics.identification.fit`), refused when
   the motion does not excite them.
4. Physically consistent link parameters that reproduce them are found
   (:mod:`~manip_dynamics.identification.consistent`).
5. The nominal model, the base-parameter fit and the consistent parameters predict
   the held-out torques (:class:`Evaluation`).

The configuration's payload and armature are known and subtracted
(:mod:`~manip_dynamics.identification.regressor`).
"""

import dataclasses
from typing import Dict
from typing import Optional
from typing import Tuple

import numpy as np
from numpy.typing import NDArray

from manip_dynamics.identification.bag import JointStateBag
from manip_dynamics.identification.base import base_parameters
from manip_dynamics.identification.base import BaseParameters
from manip_dynamics.identification.consistent import consistent_parameters
from manip_dynamics.identification.consistent import ConsistentFit
from manip_dynamics.identification.errors import IdentificationError
from manip_dynamics.identification.fit import Fit
from manip_dynamics.identification.fit import NormalEquations
from manip_dynamics.identification.fit import weighted_least_squares
from manip_dynamics.identification.regressor import Regressor
from manip_dynamics.identification.signals import Filtered
from manip_dynamics.identification.signals import FilterSettings
from manip_dynamics.identification.signals import ZeroPhaseDecimator
from manip_dynamics.node.config import Config

#: Condition numbers above this refuse the data (column-scaled, weighted base regressor).
MAX_CONDITION = 1000.0
#: The fraction of the recording held out of the fit, at its end.
HOLDOUT = 0.2
#: Fitting equations needed per base parameter.
EQUATIONS_PER_PARAMETER = 10
#: Fewest held-out samples.
MIN_HELD_OUT = 20
#: Samples per chunk of the regressor.
CHUNK = 1000
#: Rows of a joint slower than this [rad/s or m/s] are left out (see :func:`rows_used`).
MIN_VELOCITY = 0.02


@dataclasses.dataclass(frozen=True)
class Options:
    """What :func:`identify` reads and how.

    Attributes:
        topic: The JointState topic.
        start: Use samples from this time on [s after the first message] (None: all).
        end: Use samples up to this time [s after the first message] (None: all).
        validate: A second bag to evaluate on (then the whole first bag is fitted).
        settings: Filter and decimation.
        max_condition: Refuse data with a larger condition number.
        holdout: Fraction of the recording held out, at its end (without ``validate``).
        min_velocity: Rows of a joint moving slower are left out [rad/s or m/s].
    """

    topic: str = '/joint_states'
    start: Optional[float] = None
    end: Optional[float] = None
    validate: Optional[str] = None
    settings: FilterSettings = FilterSettings()
    max_condition: float = MAX_CONDITION
    holdout: float = HOLDOUT
    min_velocity: float = MIN_VELOCITY


def rows_used(samples: Filtered, min_velocity: float) -> NDArray[np.bool_]:
    """Return which rows (samples x joints) the fit and the error figures use.

    A joint's row is left out where its filtered speed is below ``min_velocity``: there
    the measured velocity does not tell the direction of Coulomb friction (sensor noise
    flips its sign; a real joint sticks), so neither the fit nor a comparison of models
    can use its torque. Each joint still passes such speeds at every reversal; a motion
    that starts and ends at rest spends longer there.
    """
    return np.abs(samples.qd) >= min_velocity


@dataclasses.dataclass
class Recording:
    """The samples of one bag.

    Attributes:
        bag: The :class:`JointStateBag` read.
        samples: The filtered, decimated samples (within start/end).
        raw: Number of joint-state samples read.
        span: Time from the first to the last sample used [s] (within start/end).
    """

    bag: JointStateBag
    samples: Filtered
    raw: int
    span: float


def read_recording(path: str, topic: str, regressor: Regressor, settings: FilterSettings,
                   start: Optional[float] = None, end: Optional[float] = None) -> Recording:
    """Read, filter and decimate one bag's joint states (within [start, end] [s]).

    Raises:
        IdentificationError: see :class:`JointStateBag`; fewer than 3 samples.
    """
    bag = JointStateBag(path, topic, regressor.joint_names)
    decimator: Optional[ZeroPhaseDecimator] = None
    raw = 0
    first_kept: Optional[float] = None
    last_kept = 0.0
    for block in bag.blocks():
        if block.t.size == 0:
            continue
        keep = np.ones(block.t.size, dtype=bool)
        if start is not None:
            keep &= block.t >= start
        if end is not None:
            keep &= block.t <= end
        raw += int(np.count_nonzero(keep))
        if keep.any():
            kept = block.t[keep]
            first_kept = float(kept[0]) if first_kept is None else first_kept
            last_kept = float(kept[-1])
        if decimator is None:
            steps = np.diff(block.t[keep])
            steps = steps[steps > 0.0]
            if steps.size < 2:
                if keep.any():
                    raise IdentificationError(f'bag {path}: too few samples on {topic} to '
                                              'tell their rate; record a longer motion')
                continue
            decimator = ZeroPhaseDecimator(regressor.n, 1.0 / float(np.median(steps)),
                                           settings, regressor.sign, bag.velocity)
        decimator.push(block.t[keep], block.q[keep],
                       None if block.qd is None else block.qd[keep], block.tau[keep])
    if decimator is None:
        raise IdentificationError(f'bag {path}: too few samples on {topic}'
                                  + (' between --start and --end' if raw == 0 else ''))
    return Recording(bag, decimator.finish(), raw, last_kept - (first_kept or 0.0))


@dataclasses.dataclass
class Evaluation:
    """Measured and predicted torques of the held-out samples.

    Attributes:
        t: Times [s] (N,).
        measured: Filtered measured torques (N x n) [N·m].
        predicted: {'nominal', 'base fit', 'identified'}: predicted torques (N x n).
        source: What was held out ("the last 20 % of BAG", or the validation bag).
        used: The rows (N x n) the figures use (:func:`rows_used`).
    """

    t: NDArray[np.float64]
    measured: NDArray[np.float64]
    predicted: Dict[str, NDArray[np.float64]]
    source: str
    used: NDArray[np.bool_]

    def rms(self, model: str) -> NDArray[np.float64]:
        """Return the RMS residual per joint [N·m] of a model (rows used)."""
        residual = np.where(self.used, self.measured - self.predicted[model], 0.0)
        return np.sqrt(np.sum(residual ** 2, axis=0) / np.maximum(self.used.sum(axis=0), 1))

    def r2(self, model: str) -> NDArray[np.float64]:
        """Return R^2 per joint: 1 - SS_res / SS_tot (0: no better than the mean)."""
        count = np.maximum(self.used.sum(axis=0), 1)
        residual = np.sum(np.where(self.used, self.measured - self.predicted[model], 0.0) ** 2,
                          axis=0)
        mean = np.sum(np.where(self.used, self.measured, 0.0), axis=0) / count
        total = np.sum(np.where(self.used, self.measured - mean, 0.0) ** 2, axis=0)
        with np.errstate(divide='ignore', invalid='ignore'):
            return np.where(total > 0.0, 1.0 - residual / total, -np.inf)

    def error(self, model: str) -> float:
        """Return the relative torque error |tau - tau_hat|_F / |tau|_F over all used rows."""
        residual = np.where(self.used, self.measured - self.predicted[model], 0.0)
        measured = np.where(self.used, self.measured, 0.0)
        return float(np.sqrt(np.sum(residual ** 2) / max(np.sum(measured ** 2), 1e-300)))


@dataclasses.dataclass
class Identification:
    """Everything :func:`identify` found.

    Attributes:
        config: The BASE configuration.
        regressor: Its :class:`Regressor` (nominal parameters included).
        base: The base parameters.
        fit: The weighted least-squares fit.
        consistent: The consistent parameters.
        recording: The fitted bag's samples.
        validation: The validation bag's samples, or None.
        train: The fitted samples.
        held_out: The held-out samples.
        evaluation: The predictions of the held-out samples.
        options: The options used.
    """

    config: Config
    regressor: Regressor
    base: BaseParameters
    fit: Fit
    consistent: ConsistentFit
    recording: Recording
    validation: Optional[Recording]
    train: Filtered
    held_out: Filtered
    evaluation: Evaluation
    options: Options


def regressor_of(config: Config) -> Regressor:
    """Return the :class:`Regressor` of a configuration (its friction is the nominal)."""
    friction = config.friction
    return Regressor(config.model, friction.sign_epsilon, friction.viscous, friction.coulomb)


def normal_equations(regressor: Regressor, base: BaseParameters, samples: Filtered,
                     used: NDArray[np.bool_]) -> NormalEquations:
    """Accumulate the base regressor's normal equations over samples, chunk by chunk.

    Args:
        used: The rows to use (N x n), see :func:`rows_used`.
    """
    equations = NormalEquations(regressor.n, base.size)
    for a in range(0, samples.count, CHUNK):
        part = slice(a, a + CHUNK)
        Y = regressor.stack(samples.q[part], samples.qd[part], samples.qdd[part],
                            samples.sgn[part])
        y = samples.tau[part] - regressor.known(Y, samples.qdd[part])
        equations.add(base.columns(Y), y, used[part])
    return equations


def predict(regressor: Regressor, base: BaseParameters, samples: Filtered,
            parameters: Dict[str, NDArray[np.float64]]) -> Dict[str, NDArray[np.float64]]:
    """Return the torques (N x n) of named parameter sets on samples.

    Args:
        parameters: {name: pi (P,) or theta (p,)}: a vector of base size is taken as
            base parameters.
    """
    out = {name: np.empty((samples.count, regressor.n)) for name in parameters}
    for a in range(0, samples.count, CHUNK):
        part = slice(a, a + CHUNK)
        Y = regressor.stack(samples.q[part], samples.qd[part], samples.qdd[part],
                            samples.sgn[part])
        known = regressor.known(Y, samples.qdd[part])
        for name, values in parameters.items():
            columns = base.columns(Y) if values.size == base.size else Y
            out[name][part] = columns @ values + known
    return out


def _split(samples: Filtered, holdout: float) -> Tuple[Filtered, Filtered]:
    if samples.count == 0:
        return samples, samples
    cut = samples.t[0] + (1.0 - holdout) * (samples.t[-1] - samples.t[0])
    return samples.select(samples.t < cut), samples.select(samples.t >= cut)


def _enough(samples: Filtered, base: BaseParameters, n: int, what: str) -> None:
    needed = -(-EQUATIONS_PER_PARAMETER * base.size // n)
    if samples.count < needed:
        rate = samples.rate / samples.decimation
        raise IdentificationError(
            f'too few samples: {what} has {samples.count} usable samples after filtering '
            f'({samples.count / rate:.1f} s at {rate:g} Hz); {needed} are needed for '
            f'{base.size} base parameters: record at least {needed / rate / 0.8:.0f} s of '
            'motion')


def identify(config: Config, bag: str, options: Options = Options()) -> Identification:
    """Identify the arm of ``config`` from a bag (module doc).

    Raises:
        IdentificationError: the bag, the motion or the fit cannot give a result (its
            message says what to do).
    """
    regressor = regressor_of(config)
    base = base_parameters(regressor)
    recording = read_recording(bag, options.topic, regressor, options.settings,
                               options.start, options.end)
    validation = None
    if options.validate:
        validation = read_recording(options.validate, options.topic, regressor,
                                    options.settings)
        train, held_out = recording.samples, validation.samples
        source = f'the validation bag {options.validate}'
    else:
        train, held_out = _split(recording.samples, options.holdout)
        source = f'the last {100 * options.holdout:g} % of the bag'
    _enough(train, base, regressor.n, f'bag {bag}' + ('' if options.validate else
                                                      ' (its first 80 %)'))
    if held_out.count < MIN_HELD_OUT:
        raise IdentificationError(f'too few samples held out: {held_out.count} in {source}; '
                                  'record a longer motion')
    equations = normal_equations(regressor, base, train,
                                 rows_used(train, options.min_velocity))
    fit = weighted_least_squares(equations, options.max_condition, base.names)
    consistent = consistent_parameters(base.K, fit.theta, fit.weighted_A, regressor.nominal,
                                       regressor.n)
    predicted = predict(regressor, base, held_out, {
        'nominal': regressor.nominal, 'base fit': fit.theta, 'identified': consistent.pi})
    evaluation = Evaluation(held_out.t, held_out.tau, predicted, source,
                            rows_used(held_out, options.min_velocity))
    return Identification(config, regressor, base, fit, consistent, recording, validation,
                          train, held_out, evaluation, options)
