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


"""Joint friction: viscous F_v qd plus Coulomb F_s sign(qd), per joint.

Pinocchio reads a URDF's ``<dynamics damping friction>`` but its RNEA ignores
them, so friction is added here. ``sign_epsilon`` optionally smooths the sign
into ``tanh(qd / sign_epsilon)`` (a velocity [rad/s or m/s]); 0 keeps the
exact sign, with sign(0) = 0.
"""

from typing import Optional
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray

from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.values import number


def as_coefficients(name: str, values: ArrayLike, n: int,
                    names: Optional[Sequence[str]] = None) -> NDArray[np.float64]:
    """Validate a per-joint, non-negative, finite coefficient array.

    Args:
        name: Parameter name for the error message.
        values: Sequence of numbers, one per joint.
        n: Number of joints expected.
        names: Joint names, to say which entry is wrong.

    Returns:
        A float64 array of length n (a fresh copy).

    Raises:
        DimensionError, InvalidParameterError.
    """
    try:
        array = np.array(values, dtype=float).reshape(-1)
    except (TypeError, ValueError) as err:
        raise InvalidParameterError(name, values, 'must be a list of numbers') from err
    if array.size != n:
        raise DimensionError(name, array.size, f'{n} (one per joint'
                             + (f': {list(names)})' if names is not None else ')'))
    bad = np.flatnonzero(~np.isfinite(array) | (array < 0.0))
    if bad.size:
        i = int(bad[0])
        which = f'[{i}]' + (f' ({names[i]})' if names is not None else '')
        raise InvalidParameterError(f'{name}{which}', float(array[i]),
                                    'must be finite and >= 0')
    return array


class Friction:
    """Per-joint viscous and Coulomb friction, F_v qd + F_s sign(qd).

    Args:
        viscous: Viscous coefficients F_v per joint [N·m·s/rad or N·s/m].
        coulomb: Coulomb levels F_s per joint [N·m or N].
        sign_epsilon: Smoothing velocity [rad/s]; 0 means the exact sign.
        names: Joint names, for error messages.
    """

    __slots__ = ('viscous', 'coulomb', 'sign_epsilon', 'n', '_active')

    def __init__(self, viscous: ArrayLike, coulomb: ArrayLike, sign_epsilon: float = 0.0,
                 names: Optional[Sequence[str]] = None) -> None:
        n = len(names) if names is not None else np.size(viscous)
        self.n = n
        self.viscous = as_coefficients('friction.viscous', viscous, n, names)
        self.coulomb = as_coefficients('friction.coulomb', coulomb, n, names)
        self.sign_epsilon = number('friction.sign_epsilon', sign_epsilon,
                                   'must be finite and >= 0 [rad/s]', lambda x: x >= 0.0)
        self.viscous.flags.writeable = False
        self.coulomb.flags.writeable = False
        self._active = bool(self.viscous.any() or self.coulomb.any())

    @classmethod
    def zero(cls, n: int) -> 'Friction':
        """Return friction-free coefficients for n joints."""
        return cls(np.zeros(n), np.zeros(n))

    @property
    def active(self) -> bool:
        """True when any coefficient is non-zero."""
        return self._active

    def torques(self, qd: NDArray[np.float64],
                out: Optional[NDArray[np.float64]] = None) -> NDArray[np.float64]:
        """Return F_v qd + F_s sign(qd) [N·m]: a new array of length n, or ``out`` filled.

        Args:
            qd: Joint velocities, a float array of length n.
            out: Optional float64 array of length n to write into (not ``qd``).
        """
        if out is None:
            if not self._active:
                return np.zeros(self.n)
            if self.sign_epsilon > 0.0:
                sign = np.tanh(qd / self.sign_epsilon)
            else:
                sign = np.sign(qd)
            return self.viscous * qd + self.coulomb * sign
        if not self._active:
            out.fill(0.0)
            return out
        # The same products and sum as above, in place (IEEE * and + commute).
        if self.sign_epsilon > 0.0:
            np.divide(qd, self.sign_epsilon, out=out)
            np.tanh(out, out=out)
        else:
            np.sign(qd, out=out)
        out *= self.coulomb
        out += self.viscous * qd
        return out

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, Friction) and self.sign_epsilon == other.sign_epsilon
                and np.array_equal(self.viscous, other.viscous)
                and np.array_equal(self.coulomb, other.coulomb))

    def __repr__(self) -> str:
        return (f'Friction(viscous={self.viscous.tolist()}, coulomb={self.coulomb.tolist()}, '
                f'sign_epsilon={self.sign_epsilon})')
