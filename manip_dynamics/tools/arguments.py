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

"""Checks of the tools' command-line arguments, as argparse types (no ROS needed).

Each function takes the argument's text and returns its value, or raises
:class:`argparse.ArgumentTypeError` with what is wrong, which argparse prints as
``<tool>: error: argument --x: <what>`` after the usage line, with exit code 2:
a bad value is refused before anything is computed or recorded.

* :func:`finite`, :func:`positive`, :func:`in_range`: finite numbers (NaN and infinities
  refused).
* :func:`ros_name`: a node name usable as the prefix of its topics, by the rules of
  ROS 2 topic names (tokens of letters, digits and ``_`` not starting with a digit,
  separated by single ``/``; absolute, relative or ``~``; ``{node}`` substitutions, and
  ``{ns}`` or ``{namespace}`` first); not empty.
* :func:`file_to_write`: a file whose directory exists (or can be made) and takes a new
  file, with a suffix added when missing.
"""

import argparse
import math
import os
import re
import tempfile
from typing import Callable

_TOKEN = r'(?:[A-Za-z_][A-Za-z0-9_]*|\{node\})'
_NAME = re.compile(rf'^(?:~|/{_TOKEN}|\{{(?:ns|namespace)\}}|{_TOKEN})(?:/{_TOKEN})*$')


def finite(text: str) -> float:
    """Return the finite number that ``text`` holds."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'{text!r} is not a finite number')
    return value


def positive(text: str) -> float:
    """Return the finite number > 0 that ``text`` holds."""
    value = finite(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f'{text!r} must be > 0')
    return value


def in_range(low: float, high: float, unit: str = '') -> Callable[[str], float]:
    """Return an argparse type for a finite number in [low, high] (``unit`` for messages)."""
    def check(text: str) -> float:
        value = finite(text)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(
                f'{text!r} must be between {low:g} and {high:g}{unit}')
        return value
    return check


def ros_name(text: str) -> str:
    """Return a node name (a trailing ``/`` dropped) that prefixes valid topic names."""
    name = text.rstrip('/')
    if not _NAME.match(name):
        raise argparse.ArgumentTypeError(
            f'{text!r} is not a valid ROS name: names of letters, digits and _, not '
            'starting with a digit, joined by single /, e.g. /right/dynamics_node')
    return name


def file_to_write(suffix: str, new_directories: bool = False) -> Callable[[str], str]:
    """Return an argparse type for a file to write, ``suffix`` (e.g. '.npz') added if missing.

    The directory must exist (or, with ``new_directories``, its nearest existing ancestor,
    in which the writer creates the rest) and accept a new file, tried with an anonymous
    temporary file that leaves nothing behind; the path must not be a directory, and an
    existing file must be writable.
    """
    def check(text: str) -> str:
        if os.path.isdir(text) or text.endswith(os.sep):
            example = os.path.join(text, 'name' + suffix)
            raise argparse.ArgumentTypeError(
                f'{text} is a directory: name a file in it, e.g. {example}')
        path = text if text.endswith(suffix) else text + suffix
        directory = os.path.dirname(os.path.abspath(path))
        if os.path.isdir(path):
            raise argparse.ArgumentTypeError(f'{path} is a directory')
        existing = directory
        while new_directories and not os.path.exists(existing):
            existing = os.path.dirname(existing)
        if not os.path.isdir(existing):
            raise argparse.ArgumentTypeError(
                f'directory {directory} does not exist: create it or write elsewhere')
        try:
            with tempfile.TemporaryFile(dir=existing):
                pass
        except OSError as err:
            raise argparse.ArgumentTypeError(
                f'cannot write into {existing} ({err.strerror}): write elsewhere') from None
        if os.path.exists(path) and not os.access(path, os.W_OK):
            raise argparse.ArgumentTypeError(f'{path} exists and is not writable')
        return path
    return check
