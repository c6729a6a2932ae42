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

"""Where the live view draws: in place on a terminal (like top), plain blocks elsewhere.

:class:`InPlaceScreen` redraws each frame from the top-left corner of the
terminal (cursor home, erase to the end of the screen, the lines), with the
cursor hidden meanwhile. A frame never holds more rows than the terminal
minus one, counting the rows a long line wraps onto: a frame taller than the
terminal would scroll it on every redraw, and cursor home would then land in
the middle of the previous frame, stacking partial tables in the scrollback.
:meth:`InPlaceScreen.close` leaves the terminal clean: attributes reset,
cursor shown, on an empty line below the last frame.

:class:`PlainScreen` writes each frame as a block followed by a blank line,
for a pipe or a file. :func:`open_screen` picks one for a stream.
"""

import math
import os

#: Cursor to the top-left corner, then erase from there to the end of the screen.
CLEAR = '\x1b[H\x1b[J'
HIDE_CURSOR = '\x1b[?25l'
SHOW_CURSOR = '\x1b[?25h'
RESET_ATTRIBUTES = '\x1b[0m'
#: Back to column 0 and erase the line (e.g. the '^C' the terminal echoed there).
ERASE_CURRENT_LINE = '\r\x1b[K'


def rows_of(line, columns):
    """Return the terminal rows a line without control characters takes at this width."""
    return max(1, math.ceil(len(line) / columns))


def fit(lines, columns, rows):
    """Return the first lines that fit in ``rows - 1`` rows, with a note if some are left out.

    Args:
        lines: The frame, one string per line.
        columns: Terminal width [characters].
        rows: Terminal height [lines], at least 2; one row stays free for the cursor.
    """
    budget = rows - 1
    if sum(rows_of(line, columns) for line in lines) <= budget:
        return list(lines)
    kept = []
    used = 0
    for line in lines:
        need = rows_of(line, columns)
        if used + need > budget - 1:  # keep a row for the note
            break
        kept.append(line)
        used += need
    return kept + [f'... {len(lines) - len(kept)} more lines: enlarge the terminal'[:columns]]


class InPlaceScreen:
    """Redraws frames in place on a terminal.

    Args:
        stream: A text stream whose file descriptor is a terminal.
    """

    def __init__(self, stream):
        self._stream = stream
        self._started = False

    def size(self):
        """Return (columns, rows) of the terminal, or None if it does not say."""
        try:
            size = os.get_terminal_size(self._stream.fileno())
        except (AttributeError, OSError, ValueError):
            return None
        if size.columns <= 0 or size.lines <= 1:
            return None  # e.g. the pseudo-terminal of a launcher that never sized it
        return size.columns, size.lines

    def draw(self, lines):
        """Replace the previous frame by ``lines`` (strings without newlines)."""
        size = self.size()
        if size is not None:
            lines = fit(lines, *size)
        text = CLEAR + ''.join(line + '\n' for line in lines)
        if not self._started:
            text = HIDE_CURSOR + text
            self._started = True
        self._stream.write(text)
        self._stream.flush()

    def close(self):
        """Reset attributes and show the cursor, on a fresh line below the last frame."""
        if not self._started:
            return
        self._started = False
        try:
            self._stream.write(ERASE_CURRENT_LINE + RESET_ATTRIBUTES + SHOW_CURSOR)
            self._stream.flush()
        except (OSError, ValueError):
            pass  # the terminal went away: nothing left to restore


class PlainScreen:
    """Writes each frame as a block of lines followed by a blank line.

    Args:
        stream: A text stream (a pipe, a file).
    """

    def __init__(self, stream):
        self._stream = stream

    def draw(self, lines):
        """Append the frame."""
        self._stream.write('\n'.join(lines) + '\n\n')
        self._stream.flush()

    def close(self):
        """Nothing to restore."""


def open_screen(stream):
    """Return an :class:`InPlaceScreen` for a terminal ``stream``, else a :class:`PlainScreen`."""
    try:
        tty = stream.isatty()
    except (AttributeError, ValueError):
        tty = False
    return InPlaceScreen(stream) if tty else PlainScreen(stream)
