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


"""Zero-phase filtering, differentiation and decimation of joint samples, streamed.

Identification needs qdd, which no sensor gives, and torques free of sensor noise.
Offline, both come from a zero-phase low-pass: a Butterworth filter run forwards and
backwards (SciPy's ``butter`` and ``sosfiltfilt``), so that filtering delays nothing.
qdd is the derivative of the filtered velocity (central differences at the input rate,
far above the cutoff); the torques go through the same filter, and so does the
Coulomb column sgn(qd) of the measured velocity ("parallel filtering", Gautier 1997):
the filter is then applied alike to both sides of tau = Y pi, so the sign's steps at
velocity reversals do not break the equation. The other columns of Y are computed from
the filtered q, qd, qdd: they vary far slower than the cutoff.

The filter is also the anti-alias filter of the decimation that follows: only every
r-th filtered sample is kept (:attr:`FilterSettings.fit_rate`), enough for a motion
whose content lies well below the cutoff, and what keeps the regressor of a long
recording small.

:class:`ZeroPhaseDecimator` does this in a stream, so that a recording of any length
is filtered in bounded memory: samples are put on a uniform time grid (linear
interpolation between stamps, which removes jitter), gathered in blocks, and each block
is filtered together with :attr:`ZeroPhaseDecimator.overlap` samples on either side,
the number after which the filter's transient has decayed below 1e-10: the kept
interior equals one ``sosfiltfilt`` of the whole segment to that accuracy. A gap
between stamps longer than :data:`GAP_PERIODS` periods (and 20 ms) ends a segment;
each segment is filtered on its own and its first and last half overlap are
dropped (the filter's edge transients).
"""

import dataclasses
from typing import Callable
from typing import List
from typing import Optional
from typing import Tuple
from typing import Union

import numpy as np
from numpy.typing import NDArray
import scipy.signal

#: A step between stamps longer than this many periods (and 20 ms) is a gap.
GAP_PERIODS = 5.0
#: The filter's transient below this relative size counts as decayed.
DECAY = 1e-10
#: Grid samples filtered per block (besides the overlaps).
BLOCK = 8192


@dataclasses.dataclass(frozen=True)
class FilterSettings:
    """How samples are filtered and decimated.

    Attributes:
        cutoff: Cutoff frequency of the low-pass [Hz] (lowered to 0.4 times the input
            rate when that is lower).
        order: Order of the Butterworth filter (run twice: zero phase).
        fit_rate: Rate of the decimated samples [Hz] (at least 2.5 cutoffs).
    """

    cutoff: float = 10.0
    order: int = 4
    fit_rate: float = 50.0


@dataclasses.dataclass
class Filtered:
    """Filtered, decimated samples (arrays N x n in joint order, t N).

    Attributes:
        t: Sample times [s].
        q, qd, qdd: Filtered positions, velocities and accelerations.
        tau: Filtered measured torques.
        sgn: Filtered sgn(qd) of the measured velocity (the Coulomb columns).
        rate: Input rate [Hz] (the grid's).
        cutoff: Cutoff used [Hz].
        decimation: Every how many grid samples one is kept.
        segments: Number of segments (one plus the gaps).
        gaps: Durations of the gaps that split segments [s].
        dropped: Input samples dropped because their stamp did not increase.
        velocity_measured: False when qd came from differentiating q.
    """

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]
    tau: NDArray[np.float64]
    sgn: NDArray[np.float64]
    rate: float
    cutoff: float
    decimation: int
    segments: int
    gaps: List[float]
    dropped: int
    velocity_measured: bool

    @property
    def count(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    def select(self, keep: Union[NDArray[np.bool_], NDArray[np.intp]]) -> 'Filtered':
        """Return the samples where ``keep`` (a boolean mask or index array) says."""
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for name in ('t', 'q', 'qd', 'qdd', 'tau', 'sgn'):
            fields[name] = fields[name][keep]
        return Filtered(**fields)


def transient_length(sos: NDArray[np.float64]) -> int:
    """Return the samples after which the filter's slowest pole has decayed to DECAY."""
    radius = max(float(np.abs(np.roots(section[3:])).max()) for section in sos)
    return int(np.ceil(np.log(DECAY) / np.log(radius))) if radius > 0.0 else 1


class ZeroPhaseDecimator:
    """Turns raw joint samples, pushed in stamp order, into :class:`Filtered` samples.

    Args:
        n: Number of joints.
        rate: The input's sample rate [Hz] (its median; defines the grid).
        settings: Filter and decimation.
        sign: The Coulomb column's sgn(qd) (the node's sign model).
        velocity: Whether the pushed samples carry measured velocities; without them
            qd is the derivative of the filtered q, and sgn is taken of that qd.
        block: Grid samples filtered per block (besides the overlaps).
    """

    def __init__(self, n: int, rate: float, settings: FilterSettings,
                 sign: Callable[[NDArray[np.float64]], NDArray[np.float64]], velocity: bool = True,
                 block: int = BLOCK):
        self.n = n
        self.rate = float(rate)
        self.period = 1.0 / self.rate
        self.cutoff = min(float(settings.cutoff), 0.4 * self.rate)
        self.decimation = max(1, min(int(round(self.rate / settings.fit_rate)),
                                     int(self.rate / (2.5 * self.cutoff))))
        self.sos = scipy.signal.butter(settings.order, self.cutoff / (0.5 * self.rate),
                                       output='sos')
        self.overlap = transient_length(self.sos)
        self.edge = max(self.overlap // 2, 3 * self.decimation)
        self.gap = max(GAP_PERIODS * self.period, 0.02)
        self.velocity = velocity
        self._sign = sign
        self._block = int(block)
        self._channels = 4 * n if velocity else 2 * n
        # (t, q, qd, qdd, tau, sgn) of each processed block
        self._out: List[Tuple[NDArray[np.float64], ...]] = []
        self.segments = 0
        self.gaps: List[float] = []
        self.dropped = 0
        self._last_t: Optional[float] = None
        self._segment_open = False

    # -- input -----------------------------------------------------------------------

    def push(self, t: NDArray[np.float64], q: NDArray[np.float64],
             qd: Optional[NDArray[np.float64]], tau: NDArray[np.float64]) -> None:
        """Add raw samples: stamps t (k,) [s] and arrays k x n (qd None without velocity).

        Stamps must increase; a sample whose stamp does not is dropped and counted.
        """
        t = np.asarray(t, dtype=float)
        if t.size == 0:
            return
        parts = [q, qd, tau, self._sign(qd)] if self.velocity and qd is not None else [q, tau]
        values = np.hstack([np.asarray(p, dtype=float).reshape(t.size, self.n)
                            for p in parts])
        previous = -np.inf if self._last_t is None else self._last_t
        keep = t > np.maximum.accumulate(np.concatenate([[previous], t[:-1]]))
        self.dropped += int(t.size - np.count_nonzero(keep))
        t, values = t[keep], values[keep]
        if t.size == 0:
            return
        steps = np.diff(np.concatenate([[previous], t]))
        starts = np.flatnonzero(steps > self.gap)
        bounds = [int(i) for i in starts] + [int(t.size)]
        if not starts.size or starts[0] != 0:
            bounds = [0] + bounds
        for a, b in zip(bounds[:-1], bounds[1:]):
            if a in starts and self._segment_open:
                self.gaps.append(float(t[a] - self._last_t))
                self._close()
            self._append(t[a:b], values[a:b])
            self._last_t = float(t[b - 1])

    def _append(self, t: NDArray[np.float64], values: NDArray[np.float64]) -> None:
        if not self._segment_open:
            self._segment_open = True
            self.segments += 1
            self._t0 = float(t[0])
            self._raw = (t[:0], values[:0])  # a segment's first push brings its first sample
            self._next = 0
            self._buffer: List[NDArray[np.float64]] = []
            self._buffered = 0
            self._start = 0
            self._emitted = 0
        raw_t = np.concatenate([self._raw[0], t])
        raw_v = np.vstack([self._raw[1], values])
        last = int(np.floor((raw_t[-1] - self._t0) / self.period + 1e-9))
        if last >= self._next:
            grid = self._t0 + self.period * np.arange(self._next, last + 1)
            i = np.clip(np.searchsorted(raw_t, grid, side='right') - 1, 0, raw_t.size - 2) \
                if raw_t.size > 1 else np.zeros(grid.size, dtype=int)
            if raw_t.size > 1:
                w = ((grid - raw_t[i]) / (raw_t[i + 1] - raw_t[i]))[:, None]
                gridded = raw_v[i] * (1.0 - w) + raw_v[i + 1] * w
            else:
                gridded = np.repeat(raw_v[:1], grid.size, axis=0)
            self._buffer.append(gridded)
            self._buffered += grid.size
            self._next = last + 1
        self._raw = (raw_t[-1:], raw_v[-1:])
        if self._start + self._buffered - self.overlap - self._emitted >= self._block:
            self._process(final=False)

    # -- filtering -------------------------------------------------------------------

    def _process(self, final: bool) -> None:
        window = np.vstack(self._buffer) if len(self._buffer) > 1 else self._buffer[0]
        end = self._start + window.shape[0]
        stop = end - self.edge if final else end - self.overlap
        if final and window.shape[0] < 2 * self.edge + 1:
            self._buffer, self._buffered = [], 0
            return
        filtered = scipy.signal.sosfiltfilt(self.sos, window, axis=0)
        n, T = self.n, self.period
        index = np.arange(max(self._emitted, self.edge), stop)
        index = index[index % self.decimation == 0]
        local = index - self._start
        if local.size:
            q = filtered[:, :n]
            if self.velocity:
                qd = filtered[:, n:2 * n]
                tau = filtered[:, 2 * n:3 * n]
                sgn = filtered[local, 3 * n:]
            else:
                qd = np.gradient(q, T, axis=0)
                tau = filtered[:, n:2 * n]
                sgn = self._sign(qd[local])
            qdd = np.gradient(qd, T, axis=0)
            self._out.append((self._t0 + T * index, q[local], qd[local], qdd[local],
                              tau[local], sgn))
        self._emitted = max(self._emitted, stop)
        keep_from = max(self._start, self._emitted - self.overlap)
        rest = window[keep_from - self._start:]
        self._buffer, self._buffered, self._start = [rest], rest.shape[0], keep_from

    def _close(self) -> None:
        if self._segment_open and self._buffered:
            self._process(final=True)
        self._segment_open = False

    def finish(self) -> Filtered:
        """Filter what is left and return every filtered, decimated sample."""
        self._close()
        n = self.n
        if self._out:
            t, q, qd, qdd, tau, sgn = (np.concatenate(parts) for parts in zip(*self._out))
        else:
            t = np.zeros(0)
            q = qd = qdd = tau = sgn = np.zeros((0, n))
        return Filtered(t, q, qd, qdd, tau, sgn, self.rate, self.cutoff, self.decimation,
                        self.segments, self.gaps, self.dropped, self.velocity)
