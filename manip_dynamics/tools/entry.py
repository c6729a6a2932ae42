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


"""Console scripts of the identification tools, with BLAS set up before numpy loads.

Identification works on small matrices (a few hundred rows, under a hundred columns),
where a multi-threaded BLAS only adds the cost of waking its threads, and on a machine
whose cores are busy far more. Unless the user chose otherwise, OpenBLAS (NumPy's and
SciPy's) is told to use one thread; that has to happen before NumPy is imported.
"""

import os
import signal
import sys
from types import FrameType
from typing import Callable
from typing import Optional


def _single_threaded_blas() -> None:
    if 'numpy' not in sys.modules:
        for name in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS'):
            os.environ.setdefault(name, '1')


def _interrupt(signum: int, frame: Optional[FrameType]) -> None:
    raise KeyboardInterrupt


def _run(prog: str, main: Callable[[], Callable[[], int]]) -> int:
    """Run a tool's main: SIGTERM stops it as Ctrl-C does (its temporary files removed).

    A Ctrl-C while the tool's modules load (seconds: Pinocchio, SciPy, cvxpy) is one line
    too; the tools handle it themselves from then on.
    """
    _single_threaded_blas()
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        return main()()
    except KeyboardInterrupt:
        print(f'{prog}: interrupted; nothing written', file=sys.stderr)
        return 130


def identify() -> int:
    """Run dynamics_identify."""
    def load() -> Callable[[], int]:
        from manip_dynamics.tools.identify import main
        return main
    return _run('dynamics_identify', load)


def excitation() -> int:
    """Run dynamics_excitation."""
    def load() -> Callable[[], int]:
        from manip_dynamics.tools.excitation import main
        return main
    return _run('dynamics_excitation', load)


if __name__ == '__main__':
    sys.exit(identify())
