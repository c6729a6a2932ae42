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

"""Checking the numbers the core is given: one home for 'a finite number in range'.

Every core function that takes a gain, a threshold, a mass or a vector checks it here,
so a wrong value always raises the same kind of error, naming the argument, the value
and what was expected.
"""

import math
from typing import Callable
from typing import Optional
from typing import Sequence
from typing import Union

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray

from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.errors import NonFiniteError

#: Numbers read one by one (unpacked, iterated): a list or tuple of floats, or a float array.
FloatSequence = Union[Sequence[float], NDArray[np.float64]]


def number(name: str, value: object, expected: str,
           valid: Optional[Callable[[float], bool]] = None, allow_inf: bool = False) -> float:
    """Return ``value`` as a float if it is a number that ``valid`` accepts.

    Args:
        name: What the value is, for the message.
        value: The value given.
        expected: What is expected, e.g. 'must be finite and > 0 [1/s]'.
        valid: f(x) -> bool on the float (default: any); NaN is never valid.
        allow_inf: Whether +-inf may pass (to ``valid``).

    Raises:
        InvalidParameterError: not a number, NaN, infinite (unless allowed), or invalid.
    """
    try:
        x = float(value)  # type: ignore[arg-type]  # anything float() takes; else refused
    except (TypeError, ValueError):
        x = math.nan
    if math.isnan(x) or (math.isinf(x) and not allow_inf) or \
            (valid is not None and not valid(x)):
        raise InvalidParameterError(name, value, expected)
    return x


def finite_vector(name: str, value: ArrayLike, size: int, unit: str = '',
                  what: str = '') -> NDArray[np.float64]:
    """Return ``value`` as a float array of ``size`` finite numbers (a fresh copy).

    Args:
        name: What the value is, for the message.
        value: A sequence of numbers.
        size: The length expected.
        unit: Unit for the message, e.g. '[m]'.
        what: Extra description of the entries, e.g. '[x, y, z] in the end-effector frame'.

    Raises:
        InvalidParameterError: not numbers.
        DimensionError: not ``size`` entries.
        NonFiniteError: a NaN or Inf entry (its index is named).
    """
    try:
        x = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, value, f'must be {size} numbers {unit}'.rstrip()) \
            from None
    if x.size != size:
        raise DimensionError(f'{name} ({what})' if what else name, x.size, size)
    if not np.isfinite(x).all():
        raise NonFiniteError(name, int(np.flatnonzero(~np.isfinite(x))[0]))
    return x
