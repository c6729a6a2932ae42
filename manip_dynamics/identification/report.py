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


"""report.md and identification.png: what an identification found, for a person to judge.

The report says, per joint, how well the nominal and the identified model predict the
held-out torques (RMS residual and R^2; a joint predicted no better than its mean
torque is flagged), the condition number, every base parameter as its combination of
link parameters with its relative uncertainty (the least determined first), what no
motion can determine, what changed per link and per joint, and the inputs' and
outputs' sha256 with the software versions. The figure plots measured and predicted
torques of the held-out part over time, one panel per joint.
"""

import datetime
import importlib.metadata
import platform
from typing import Dict
from typing import List
from typing import Sequence

import numpy as np

from manip_dynamics.core.values import FloatSequence
from manip_dynamics.identification.output import changes
from manip_dynamics.identification.pipeline import Identification
from manip_dynamics.identification.pipeline import rows_used
from manip_dynamics.identification.urdf_writer import bodies

MODELS = ('nominal', 'identified')
#: A base parameter with a larger relative standard deviation is poorly determined.
POORLY_DETERMINED = 0.1
VERSIONS = ('manip_dynamics', 'pin', 'numpy', 'scipy', 'cvxpy', 'clarabel', 'rosbags')


def versions() -> Dict[str, str]:
    """Return the versions of Python and the packages identification uses."""
    out = {'python': platform.python_version()}
    for dist in VERSIONS:
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = '?'
    return out


def _r2(value: float) -> str:
    return f'{value:.4f}' if np.isfinite(value) else '-'


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> List[str]:
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    return lines + ['| ' + ' | '.join(row) + ' |' for row in rows]


def held_out_section(identification: Identification) -> List[str]:
    """Return the lines of the held-out comparison."""
    ev = identification.evaluation
    names = identification.regressor.joint_names
    rms = {m: ev.rms(m) for m in MODELS}
    r2 = {m: ev.r2(m) for m in MODELS}
    rows = []
    for j, name in enumerate(names):
        flags = [f'{m} no better than a constant' for m in MODELS if not r2[m][j] > 0.0]
        rows.append((name, f'{rms["nominal"][j]:.4g}', _r2(r2['nominal'][j]),
                     f'{rms["identified"][j]:.4g}', _r2(r2['identified'][j]),
                     '; '.join(flags)))
    span = ev.t[-1] - ev.t[0] if ev.t.size else 0.0
    lines = [
        '## Held-out torques', '',
        f'Held out: {ev.source} ({ev.t.size} samples over {span:.1f} s, not used by the '
        'fit). Relative torque error |tau - tau_hat| / |tau| over all joints: nominal '
        f'**{100 * ev.error("nominal"):.3g} %**, identified **{100 * ev.error("identified"):.3g} '
        f'%** (the base-parameter least-squares fit, which need not be consistent: '
        f'{100 * ev.error("base fit"):.3g} %).', '']
    lines += _table(('joint', 'RMS nominal [N·m]', 'R² nominal', 'RMS identified [N·m]',
                     'R² identified', 'flag'), rows)
    lines += ['', "R² = 1 − SS_res / SS_tot about the joint's mean torque: 1 is a perfect "
              'prediction, 0 or less no better than a constant.', '',
              '![measured and predicted torques of the held-out part](identification.png)', '']
    return lines


def data_section(identification: Identification) -> List[str]:
    """Return the lines describing the input and its filtering."""
    rec = identification.recording
    samples = rec.samples
    bag = rec.bag
    skipped = ', '.join(f'{count} {why}' for why, count in bag.skipped.items()) or 'none'
    rate_out = samples.rate / samples.decimation
    used = rows_used(identification.train, identification.options.min_velocity)
    left_out = 1.0 - float(used.mean()) if used.size else 0.0
    lines = [
        '## Data', '',
        f'- Bag: `{bag.path}` ({bag.storage}), topic `{bag.topic}`: {bag.messages} messages; '
        f'{rec.raw} joint-state samples used over {rec.span:.1f} s at {samples.rate:.1f} Hz; '
        f'time base: {bag.time_base}.',
        f'- Joints: {", ".join(identification.regressor.joint_names)} (matched by name; the '
        f'messages name {", ".join(bag.names)}).',
        f'- Messages skipped: {skipped}; samples whose stamp did not increase: '
        f'{samples.dropped}; segments: {samples.segments}'
        + (f' (gaps of {", ".join(f"{g:.3f}" for g in samples.gaps)} s)' if samples.gaps
           else '') + '.',
        f'- Filter: zero-phase Butterworth, order {2 * identification.options.settings.order} '
        f'overall ({identification.options.settings.order} forwards and backwards), cutoff '
        f'{samples.cutoff:g} Hz, on q, qd, the torques and sgn(qd); qdd from the filtered '
        + ('velocity' if samples.velocity_measured else 'position (the bag has no velocities)')
        + f'; decimated to {rate_out:g} Hz.',
        f'- Fitted: {identification.train.count} samples; held out: '
        f'{identification.held_out.count}. Rows of a joint slower than '
        f'{identification.options.min_velocity:g} rad/s are left out of the fit and the '
        'error figures (the measured velocity does not tell the direction of Coulomb '
        f'friction there): {100 * left_out:.1f} % of the fitted rows.', '']
    if bag.time_base != 'header stamp':
        lines.insert(2, '**Warning: the header stamps are zero; the record time is the time '
                     'base.**')
        lines.insert(3, '')
    return lines


def identifiability_section(identification: Identification) -> List[str]:
    """Return the lines of the base parameters and what the data do not determine."""
    base, fit = identification.base, identification.fit
    theta_c = base.of(identification.consistent.pi)
    relative = fit.relative_std
    order = np.argsort(-np.where(np.isfinite(relative), relative, 1e300))
    rows = [(f'`{base.names[k]}`', f'{fit.theta[k]:.6g}', f'{100 * relative[k]:.3g} %',
             f'{theta_c[k]:.6g}') for k in order]
    poor = [base.names[k] for k in order if not relative[k] <= POORLY_DETERMINED]
    lines = [
        '## Identifiability', '',
        f'Condition number of the weighted base regressor (columns scaled to unit norm): '
        f'**{fit.condition:.4g}** (refused above {identification.options.max_condition:g}). '
        f'{base.size} base parameters stand for the {identification.regressor.size} link and '
        'friction parameters; each is the combination of link parameters its name gives '
        '(link i is everything joint i moves; parameters in its joint frame, inertias about '
        'its origin, units kg, kg·m, kg·m², N·m·s/rad, N·m).', '',
        'Least determined first; relative uncertainty = standard deviation / |value| of the '
        'weighted least-squares fit (from its residual, samples taken as independent: a '
        'lower bound); "consistent" is the combination of the physically consistent '
        'parameters that are served.', '']
    lines += _table(('base parameter', 'least squares', '± relative', 'consistent'), rows)
    lines += ['', '### What the data do not determine', '',
              '- No motion moves: ' + (', '.join(f'`{p}`' for p in base.unidentifiable)
                                       or 'nothing') + '.',
              '- Within each combination above, how the value divides among its terms; '
              'the consistent fit divides it as close to the nominal links as the '
              'constraints allow (log-determinant divergence of pseudo-inertias).',
              '- Poorly determined by this motion (relative uncertainty above '
              f'{100 * POORLY_DETERMINED:g} %): '
              + (', '.join(f'`{p}`' for p in poor) or 'none') + '.',
              '- A payload set in BASE is taken as known; link '
              f'{identification.regressor.n} (with everything fixed to it) and a payload '
              'cannot be told apart.', '']
    return lines


def _vector(x: FloatSequence, digits: int = 4) -> str:
    return '(' + ', '.join(f'{v:.{digits}g}' for v in x) + ')'


def changes_section(identification: Identification) -> List[str]:
    """Return the lines of what changed per link and per joint."""
    model = identification.config.model
    links = bodies(model.urdf, model.joint_names)
    rows = []
    for row in changes(identification):
        m0, c0, i0 = row['nominal']
        m1, c1, i1 = row['identified']
        child, merged = links[row['joint']]
        percent = f' ({100 * (m1 / m0 - 1):+.1f} %)' if m0 > 0 else ''
        rows.append((child + (f' (+ {", ".join(merged)})' if merged else ''),
                     f'{m0:.4g} → {m1:.4g}{percent}',
                     f'{_vector(c0)} → {_vector(c1)} ({100 * np.linalg.norm(c1 - c0):.2f} cm)',
                     f'{_vector(i0)} → {_vector(i1)}'))
    lines = ['## What changed', '']
    lines += _table(('link (joint frame)', 'mass [kg]', 'CoM [m]',
                     'principal moments at the CoM [kg·m²]'), rows)
    n = identification.regressor.n
    nominal, pi = identification.regressor.nominal, identification.consistent.pi
    friction = [(name, f'{nominal[10 * n + j]:.4g} → {pi[10 * n + j]:.4g}',
                 f'{nominal[11 * n + j]:.4g} → {pi[11 * n + j]:.4g}')
                for j, name in enumerate(identification.regressor.joint_names)]
    eps = identification.regressor.sign_epsilon
    sign = f'tanh(qd / {eps:g})' if eps > 0.0 else 'sign(qd)'
    lines += ['', f"Friction (model F_v qd + F_s {sign}, BASE's friction.sign_epsilon):", '']
    lines += _table(('joint', 'F_v [N·m·s/rad]', 'F_s [N·m]'), friction)
    consistent = identification.consistent
    lines += ['', f'Consistent fit: Clarabel status {consistent.status} in '
              f'{consistent.seconds:.2f} s; data misfit {consistent.misfit:.3g} (chi-square '
              'units: about 1 per well-determined base parameter moved by one standard '
              'deviation); every link has mass > 0, an inertia about its CoM positive '
              'definite and within the triangle inequalities.', '']
    return lines


def markdown(identification: Identification, command: str, inputs: Dict[str, str],
             outputs: Dict[str, str], served_misfit: float) -> str:
    """Return report.md.

    Args:
        identification: What was found.
        command: The command line.
        inputs: {file: sha256} of BASE's files and the bag's.
        outputs: {file: sha256} of the files written besides the report.
        served_misfit: The largest difference between served and fitted torques [N·m].
    """
    when = datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')
    model = identification.config.model
    lines = [f'# Identification of {model.source}', '',
             f'`{command}` ({when})', '',
             'Serve the identified model with `dynamics_node --ros-args --params-file '
             'identified.yaml`: its torques were checked against the fit (largest '
             f'difference {served_misfit:.2g} N·m on the held-out samples).', '']
    lines += held_out_section(identification)
    lines += data_section(identification)
    lines += identifiability_section(identification)
    lines += changes_section(identification)
    lines += ['## Files and versions', '']
    lines += _table(('file', 'sha256'), [(f'`{k}`', v) for k, v in
                                         list(inputs.items()) + list(outputs.items())])
    lines += ['', "A bag's sha256 is that of its files read in order: a directory's "
              'metadata.yaml, then its storage files.']
    lines += ['', ', '.join(f'{k} {v}' for k, v in versions().items()), '']
    return '\n'.join(lines)


def figure(identification: Identification, path: str) -> None:
    """Write identification.png: measured and predicted held-out torques per joint."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    ev = identification.evaluation
    names = identification.regressor.joint_names
    n = len(names)
    columns = 2 if n > 3 else 1
    rows = -(-(n + 1) // columns)
    height = 1.9 * rows + 0.9
    # Fixed margins: a constrained layout costs seconds for these many axes.
    fig = Figure(figsize=(7.0 * columns, height), dpi=100)
    fig.subplots_adjust(left=0.07, right=0.99, top=1.0 - 0.45 / height,
                        bottom=0.75 / height, hspace=0.45, wspace=0.18)
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, columns, squeeze=False).reshape(-1)
    styles = (('nominal', 'tab:orange', '--'), ('identified', 'tab:blue', '-'))
    for j in range(n):
        ax = axes[j]
        if j:
            ax.sharex(axes[0])
        ax.plot(ev.t, ev.measured[:, j], color='black', lw=1.6, label='measured (filtered)')
        for model, color, style in styles:
            ax.plot(ev.t, ev.predicted[model][:, j], color=color, ls=style, lw=1.0,
                    label=model)
        ax.set_ylabel(f'{names[j]}\n[N·m]', fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_xlabel('t [s]', fontsize=8)
    ax = axes[n]
    x = np.arange(n)
    for k, (model, color, _) in enumerate(styles):
        ax.bar(x + 0.4 * (k - 0.5), ev.rms(model), width=0.4, color=color, label=model)
    ax.set_xticks(x, [str(j + 1) for j in range(n)], fontsize=7)
    ax.set_yscale('log')
    ax.set_ylabel('RMS residual\n[N·m]', fontsize=8)
    ax.set_xlabel('joint', fontsize=8)
    ax.tick_params(labelsize=7)
    for ax in axes[n + 1:]:
        ax.set_visible(False)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc='lower center', ncols=3, fontsize=8)
    fig.suptitle(f'Held-out torques ({ev.source}): error nominal '
                 f'{100 * ev.error("nominal"):.3g} %, identified '
                 f'{100 * ev.error("identified"):.3g} %', fontsize=10)
    fig.savefig(path, format='png')
