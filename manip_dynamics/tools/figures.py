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

"""The layout the plots share: one axes per joint plus one more, in one or two columns."""

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure


def joint_grid(n, row_height, margin):
    """Return (figure, axes, columns): n joint axes and one more, sharing the time axis.

    Args:
        n: Number of joints.
        row_height: Height of one row of axes [in].
        margin: Height added for the title and the legend [in].
    """
    columns = 2 if n > 3 else 1
    rows = -(-(n + 1) // columns)
    fig = Figure(figsize=(7.0 * columns, row_height * rows + margin), dpi=100,
                 layout='constrained')
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, columns, sharex=True, squeeze=False).reshape(-1)
    return fig, axes, columns


def finish_grid(axes, n, columns):
    """Hide the unused axes and label the time axis of the bottom row."""
    for ax in axes[n + 1:]:
        ax.set_visible(False)
    for ax in axes[max(0, n + 1 - columns):n + 1]:
        ax.set_xlabel('t [s]')
        ax.xaxis.set_tick_params(labelbottom=True)
