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


"""The benchmark targets, their verdicts in BENCHMARKS.md, and what bounds a missed one.

Every verdict compares figures of the same run: the node against bare Pinocchio
(section 1), ``~/torques`` alone against the seed's outputs (section 1), the node
against the trivial relay on the same executor (sections 2 and 3).
"""

#: per-sample compute, the seed's outputs subscribed, <= this times bare Pinocchio.
COMPUTE_RATIO = 1.5
#: per-sample compute with only ~/torques subscribed <= this times the seed's outputs'
#: (the stricter reading of "all outputs": every output is slower still).
TORQUES_RATIO = 0.6
#: ~/torques p50 <= this times the relay's (EventsExecutor).
LATENCY_RATIO = 1.2
#: ~/torques p99 <= this [µs].
P99_US = 1000.0
#: CPU at 1 kHz <= this [% of one core].
CPU_PERCENT = 50.0
#: CPU at 2 kHz <= this times the relay's (EventsExecutor).
CPU_RATIO = 1.3
#: Drops at 2 kHz <= the relay's + this fraction of the samples sent.
DROPS_EXTRA = 0.001
RATES = (1000.0, 2000.0)
#: The label of the Panda's rows whose messages carry efforts (bench.cases.PANDA_EFFORTS).
EFFORTS = 'panda, efforts in the message'


def fmt(x, digits=1):
    """Format a number, or '–' for None/NaN."""
    if x is None or x != x:
        return '–'
    return f'{x:.{digits}f}'


def verdict(met, gap=''):
    """Return 'met' or '**not met** (gap)'."""
    return 'met' if met else '**not met**' + (f' ({gap})' if gap else '')


def ok(row):
    """Say whether a phase produced figures."""
    return row is not None and 'error' not in row


def cpu_us(row):
    """Return a phase's target CPU time per sample sent [µs]."""
    if row.get('cpu_s') is not None and row.get('sent'):
        return 1e6 * row['cpu_s'] / row['sent']
    return 1e4 * row['cpu_percent'] / row['rate']


def phases_by(results, target, rate, executor='default'):
    """Return the main latency phase for (target, rate, executor), or None."""
    for row in results['latency']['phases']:
        if row['target'] == target and row['rate'] == rate and row['executor'] == executor:
            return row
    return None


def compute_row(results, model, mode='stub', subscribed='seed', table='compute'):
    """Return the section-1 row of a plain model (panda, ur5), or None."""
    return next((r for r in results['compute'][table] if r['label'] == model
                 and r['mode'] == mode and r['subscribed'] == subscribed), None)


def _compute_targets(results, add):
    for mode in ('stub', 'stub, 1 ms idle'):
        for model in ('panda', 'ur5'):
            row = compute_row(results, model, mode)
            if row is None:
                continue
            r = row['ratio_median']
            which = model + ('' if mode == 'stub' else ', 1 ms idle')
            add(f"| per-sample compute ≤ {COMPUTE_RATIO}× bare Pinocchio ({which}, the seed's "
                f'outputs subscribed) | {r:.2f}× median ({fmt(row["node"]["median"])} vs '
                f'{fmt(row["bare"]["median"], 2)} µs), {row["ratio_p99"]:.2f}× p99 | '
                f'{verdict(r <= COMPUTE_RATIO, f"{r / COMPUTE_RATIO:.1f}× the target")} |')
    cases = [(mode, model) for mode in ('stub', 'stub, 1 ms idle')
             for model in ('panda', 'ur5')] + [('stub', EFFORTS)]
    for mode, model in cases:
        seed = compute_row(results, model, mode)
        alone = compute_row(results, model, mode, 'torques')
        if seed is None or alone is None:
            continue
        r = alone['node']['median'] / seed['node']['median']
        gap = f'{r / TORQUES_RATIO:.2f}× the target'
        every = compute_row(results, model, mode, 'all')
        also = (f'; {alone["node"]["median"] / every["node"]["median"]:.2f}× every output '
                f'({fmt(every["node"]["median"])} µs)' if every else '')
        which = model + ('' if mode == 'stub' else ', 1 ms idle')
        add(f'| per-sample compute with only ~/torques subscribed ≤ {TORQUES_RATIO}× '
            f"all outputs subscribed ({which}, same loop) | {r:.2f}× the seed's outputs "
            f'({fmt(alone["node"]["median"])} vs {fmt(seed["node"]["median"])} µs '
            f'median){also} | {verdict(r <= TORQUES_RATIO, gap)} |')


def _latency_targets(results, add):
    for rate in RATES:
        node = phases_by(results, 'node', rate)
        floor = phases_by(results, 'relay', rate, 'events')
        spin = phases_by(results, 'relay', rate, 'default')
        if not ok(node) or not ok(floor):
            add(f'| latency at {rate:.0f} Hz | a phase failed | **not measured** |')
            continue
        a, b = node['latency_us'], floor['latency_us']
        ratio = a['p50'] / b['p50']
        extra = spin_verdict = ''
        if ok(spin):
            r = a['p50'] / spin['latency_us']['p50']
            extra = f'; {r:.2f}× relay (rclpy.spin)'
            spin_verdict = ('; against relay (rclpy.spin): '
                            f'{"met" if r <= LATENCY_RATIO else "not met"}')
        add(f'| ~/torques p50 ≤ {LATENCY_RATIO}× relay p50 at {rate:.0f} Hz | {ratio:.2f}× '
            f'relay (events), {fmt(a["p50"], 0)} vs {fmt(b["p50"], 0)} µs{extra} | '
            f'{verdict(ratio <= LATENCY_RATIO, f"{ratio / LATENCY_RATIO:.2f}× the target")} '
            f'against relay (events){spin_verdict} |')
        gap = f'{a["p99"] / P99_US:.1f}× the target'
        add(f'| ~/torques p99 ≤ 1 ms at {rate:.0f} Hz | {fmt(a["p99"], 0)} µs (relay (events) '
            f'{fmt(b["p99"], 0)} µs) | {verdict(a["p99"] <= P99_US, gap)} |')
        add(f'| zero drops at {rate:.0f} Hz | {node["drops"]} of {node["sent"]} (relay '
            f'(events) {floor["drops"]}) | {verdict(node["drops"] == 0)} |')
        if rate != 2000.0:
            continue
        allowed = floor['drops'] + DROPS_EXTRA * node['sent']
        over = f'{node["drops"] - allowed:.0f} over'
        add(f'| drops ≤ relay (events) + {100 * DROPS_EXTRA:.1f} % of those sent at '
            f'{rate:.0f} Hz | {node["drops"]} of {node["sent"]}; relay (events) '
            f'{floor["drops"]} of {floor["sent"]}: at most {allowed:.0f} allowed | '
            f'{verdict(node["drops"] <= allowed, over)} |')
        cpu = node['cpu_percent'] / floor['cpu_percent']
        add(f'| CPU ≤ {CPU_RATIO}× relay (events) at {rate:.0f} Hz | {cpu:.2f}× '
            f'({node["cpu_percent"]:.1f} vs {floor["cpu_percent"]:.1f} % of one core) | '
            f'{verdict(cpu <= CPU_RATIO, f"{cpu / CPU_RATIO:.2f}× the target")} |')


def targets(results, add):
    """Add the Targets table."""
    lat = results['latency']
    add('## Targets')
    add('')
    add('| Target | Measured | Verdict |')
    add('|---|---|---|')
    _compute_targets(results, add)
    _latency_targets(results, add)
    _trajectory_targets(results, add)
    _identify_targets(results, add)
    node1k = phases_by(results, 'node', 1000.0)
    if ok(node1k):
        cpu = node1k['cpu_percent']
        add(f'| CPU ≤ {CPU_PERCENT:.0f} % of one core at 1 kHz | {cpu:.1f} % | '
            f'{verdict(cpu <= CPU_PERCENT, f"{cpu - CPU_PERCENT:.0f} points over")} |')
        rss = node1k['rss_kb']
        flat = abs(rss['growth']) <= 1024
        add(f'| RSS flat at 1 kHz | {rss["start"] / 1024:.1f} → {rss["end"] / 1024:.1f} MiB '
            f'({rss["growth"]:+d} KiB in {lat["duration"]:.0f} s) | {verdict(flat)} |')
    add('')


#: Issue #19: efforts + check throughput [points/s], worst ~/torques pause [ms], outputs [s].
TRAJECTORY_POINTS_PER_S = 50000.0
TRAJECTORY_PAUSE_MS = 50.0
TRAJECTORY_OUTPUTS_S = 5.0


def _trajectory_targets(results, add):
    traj = results.get('trajectory')
    if not traj:
        return
    for r in traj['throughput']:
        rate, ratio = r['points_per_s'], r['ratio_to_rnea_loop']
        add(f'| trajectory efforts + check ≥ {TRAJECTORY_POINTS_PER_S:,.0f} points/s (Panda, '
            f'{r["points"]} points, sign_epsilon {r["sign_epsilon"]:g}) | {rate:,.0f} points/s, '
            f'{ratio:.2f}× a bare `rnea` loop | {verdict(rate >= TRAJECTORY_POINTS_PER_S)} |')
    for r in traj['pause']:
        pause, after = r['worst_pause_ms'], max(r['outputs_after_ms']) / 1e3
        over = f'{pause - TRAJECTORY_PAUSE_MS:.0f} ms over'
        add(f'| ~/torques pauses ≤ {TRAJECTORY_PAUSE_MS:.0f} ms at 1 kHz while '
            f'{r["points"]}-point trajectories are processed ({r["retiming"]}) | '
            f'{pause:.1f} ms (worst gap without one {r["worst_quiet_gap_ms"]:.1f} ms) | '
            f'{verdict(pause <= TRAJECTORY_PAUSE_MS, over)} |')
        add(f'| trajectory outputs within {TRAJECTORY_OUTPUTS_S:.0f} s ({r["retiming"]}) | '
            f'{after:.2f} s at most | {verdict(after <= TRAJECTORY_OUTPUTS_S)} |')


def _identify_targets(results, add):
    ident = results.get('identify')
    if not ident:
        return
    target, anchor = ident['target'], ident['anchor']
    for r in ident['rows']:
        fast = r['seconds'] <= target['seconds']
        small = r['peak_rss_mb'] <= target['peak_rss_mb']
        what = 'identifies in' if r['messages'] <= 60000 else 'bounded memory for'
        time_part = (f" ≤ {target['seconds']:.0f} s" if r['messages'] <= 60000 else '')
        add(f"| dynamics_identify{time_part}, peak RSS ≤ {target['peak_rss_mb']:.0f} MB "
            f"({what} a bag of {r['bag']}; {anchor['tool']}: {anchor['seconds']} s, "
            f"{anchor['peak_rss_mb']:.0f} MB) | {r['seconds']:.1f} s ({r['user_s']:.1f} s CPU), "
            f"{r['peak_rss_mb']:.0f} MB; held-out error {r['error_nominal_pct']:.2f} % → "
            f"{r['error_identified_pct']:.3f} % | "
            f"{verdict((fast or r['messages'] > 60000) and small)} |")


def _compute_bounds(results, text):
    stub = compute_row(results, 'panda')
    alone = compute_row(results, 'panda', subscribed='torques')
    idle = compute_row(results, 'panda', 'stub, 1 ms idle')
    if stub and stub['ratio_median'] > COMPUTE_RATIO:
        over = stub['node']['median'] - stub['bare']['median']
        trace = stub.get('trace')
        calls = (f' The callback runs {trace["lines"]} Python lines and {trace["c_calls"]} C '
                 'calls (numpy, rclpy) per sample besides the Pinocchio calls, each a few '
                 'hundred ns on this CPU (the profile in section 1):' if trace else '')
        floor = ''
        if alone:
            floor = (f' The same holds with only `~/torques` subscribed: '
                     f'{alone["node"]["median"]:.1f} µs against '
                     f'{alone["bare"]["median"]:.1f} µs for one `rnea` plus the friction '
                     f'arithmetic in numpy ({alone["ratio_median"]:.1f}× that floor, '
                     f'{alone["trace"]["lines"]} Python lines).')
        cold = (f' With 1 ms of idle before each call, as at 1 kHz, both slow down alike '
                f'(node {idle["node"]["median"]:.0f} µs, bare {idle["bare"]["median"]:.0f} µs, '
                f'{idle["ratio_median"]:.2f}×): cold caches, not the code, set the absolute '
                'figure in the running node.' if idle else '')
        gap = stub['ratio_median'] / COMPUTE_RATIO
        text.append(
            f'- **Per-sample compute** ({stub["ratio_median"]:.2f}× bare Pinocchio for the '
            f"Panda with the seed's outputs subscribed, {gap:.1f}× the target): the node adds "
            f"{over:.1f} µs to Pinocchio's "
            f'{stub["bare"]["median"]:.1f} µs.{calls} that interpreter floor, not the '
            'arithmetic, bounds it. Every term is computed once, in place, into the '
            'preallocated message fields, and the count of lines and calls does not grow '
            f'with n (section 4).{floor} 1.5× would take the whole callback in C/C++.{cold}')
    for mode in ('stub', 'stub, 1 ms idle'):
        for model in ('panda', 'ur5'):
            _torques_bound(results, model, mode, text)
    _torques_bound(results, EFFORTS, 'stub', text)


def _torques_bound(results, model, mode, text):
    every = compute_row(results, model, mode)
    only = compute_row(results, model, mode, 'torques')
    if not every or not only or only['node']['median'] <= TORQUES_RATIO * every['node']['median']:
        return
    a, b = every['node']['median'], only['node']['median']
    lines = (f' {only["trace"]["lines"]} of {every["trace"]["lines"]} Python lines remain per '
             'sample (name lookup, input checks, the finiteness check, the effort limits, the '
             'stamp, the statistics' + (", and the payload estimator's feed, which every "
                                        'sample with efforts runs' if model == EFFORTS else '')
             + ');' if 'trace' in only and 'trace' in every else '')
    cold = ''
    if mode != 'stub':
        warm_a, warm_b = compute_row(results, model), compute_row(results, model,
                                                                  subscribed='torques')
        if warm_a and warm_b:
            cold = (f' Idle before each call adds {a - warm_a["node"]["median"]:.0f} µs to '
                    f"the seed's outputs and {b - warm_b['node']['median']:.0f} µs to ~/torques "
                    f'alone (the baselines: {every["bare"]["median"]:.0f} and '
                    f'{only["bare"]["median"]:.0f} µs against '
                    f'{warm_a["bare"]["median"]:.1f} and {warm_b["bare"]["median"]:.1f} µs '
                    'warm): refilling the caches costs nearly as much whatever is computed, '
                    'so the ratio moves towards 1 when the CPU idles between samples.')
    text.append(
        f'- **Only ~/torques subscribed ({model}, {mode})**: {b:.1f} µs against {a:.1f} µs '
        f'({b / a:.2f}×, {b / a / TORQUES_RATIO:.2f}× the target):{lines} the floor, one '
        f'`rnea` plus friction, is {only["bare"]["median"]:.1f} µs of the '
        f'{every["bare"]["median"]:.1f} µs of every term (the profile in section 1).{cold}')


def _latency_bounds(results, text):
    for rate in RATES:
        node = phases_by(results, 'node', rate)
        floor = phases_by(results, 'relay', rate, 'events')
        if not ok(node) or not ok(floor):
            continue
        a, b = node['latency_us'], floor['latency_us']
        if a['p99'] > P99_US or node['drops']:
            text.append(
                f'- **Tail and drops at {rate:.0f} Hz** (node p99 {a["p99"]:.0f} µs, '
                f'{node["drops"]} drops): the trivial relay in the same run shows p99 '
                f'{b["p99"]:.0f} µs and {floor["drops"]} drops (p99 ≤ 1 ms is '
                f'{"met" if b["p99"] <= P99_US else "missed"} by the relay itself), and other '
                f'processes used {node["foreign_cores"]:.2f} CPUs during the node\'s phase. '
                'On 2 CPUs shared by the load, the target, the sink and that work, a process '
                'kept off a CPU for more than 5 periods loses samples from the keep-last-5 '
                "queues (the QoS of the node's contract, unchanged). The tail is the "
                "machine's and rclpy's; the node's own share is its longer callback "
                '(section 2).')
        if a['p50'] > LATENCY_RATIO * b['p50']:
            text.append(_median_bound(results, node, floor, rate))
        if rate == 2000.0 and node['drops'] > floor['drops'] + DROPS_EXTRA * node['sent']:
            text.append(_drops_bound(results, node, floor, rate))
        if rate == 2000.0 and node['cpu_percent'] > CPU_RATIO * floor['cpu_percent']:
            text.append(_cpu_bound(results, node, floor, rate))
    node1k = phases_by(results, 'node', 1000.0)
    relay1k = phases_by(results, 'relay', 1000.0, 'events')
    if ok(node1k) and ok(relay1k) and node1k['cpu_percent'] > CPU_PERCENT:
        text.append(
            f'- **CPU at 1 kHz** ({node1k["cpu_percent"]:.0f} %): the relay alone costs '
            f'{relay1k["cpu_percent"]:.0f} % on the same executor.')


def _spread(results, rate, key):
    """Return (text, low, high): the range of node/relay over every phase at ``rate``.

    Both on the EventsExecutor, reliable; None with fewer than two of either. ``key``
    picks the figure: 'cpu' (CPU %) or 'p50' (median latency).
    """
    lat = results['latency']
    rows = [r for r in lat['phases'] + lat['executors'] + lat['qos']
            if ok(r) and r['rate'] == rate and r['reliability'] == 'reliable']
    value = (lambda r: r['cpu_percent']) if key == 'cpu' else (lambda r: r['latency_us']['p50'])
    relay = [value(r) for r in rows if r['target'] == 'relay' and r['executor'] == 'events']
    node = [value(r) for r in rows if r['target'] == 'node'
            and r['executor'] in ('default', 'events')]
    if len(relay) < 2 and len(node) < 2 or not relay or not node:
        return None
    low, high = min(node) / max(relay), max(node) / min(relay)
    unit, digits = ('%', 1) if key == 'cpu' else ('µs', 0)
    text = (f' Across the {len(relay)} relay (events) phases at {rate:.0f} Hz of this run '
            '(section 2 and the executor comparison) the relay itself spans '
            f'{min(relay):.{digits}f}–{max(relay):.{digits}f} {unit} and the node in its '
            f'{len(node)} phases {min(node):.{digits}f}–{max(node):.{digits}f} {unit}: '
            f'node/relay between {low:.2f}× and {high:.2f}×.')
    return text, low, high


def _median_bound(results, node, floor, rate):
    """Explain a median latency above the target with the CPU per sample of each rate."""
    a, b = node['latency_us'], floor['latency_us']
    out = (f'- **Median latency at {rate:.0f} Hz** ({a["p50"] / b["p50"]:.2f}× the relay, '
           f'{a["p50"] / b["p50"] / LATENCY_RATIO:.2f}× the target, {a["p50"] - b["p50"]:.0f} '
           f'µs more): the node spends {cpu_us(node) - cpu_us(floor):.0f} µs of CPU per '
           'sample more than the relay at this rate')
    for other in RATES:
        n, f = phases_by(results, 'node', other), phases_by(results, 'relay', other, 'events')
        if other != rate and ok(n) and ok(f):
            out += f' ({cpu_us(n) - cpu_us(f):.0f} µs at {other:.0f} Hz)'
    idle = compute_row(results, 'panda', 'stub, 1 ms idle', 'torques')
    out += (': serving a sample after an idle CPU runs with cold caches (section 1: ~/torques '
            f'alone {_torques_median(results)} µs in process warm'
            + (f', {idle["node"]["median"]:.0f} µs after 1 ms of idle' if idle else '')
            + f'{_efforts_note(results)}), and the one synchronous publish of ~/torques, '
            'which the relay pays too, comes after it.')
    cb = node.get('callback_us')
    if cb:
        out += (f' The callback takes {cb["mean"]:.0f} µs on average in the running process '
                '(its /diagnostics, the publish included).')
    spread = _spread(results, rate, 'p50')
    return out + (spread[0] if spread else '')


def _drops_bound(results, node, floor, rate):
    """Explain drops beyond the relay's at ``rate`` with the stalls seen in the same phases."""
    allowed = floor['drops'] + DROPS_EXTRA * node['sent']
    shell = phases_by(results, 'shell', rate, 'events')
    others = f'the relay\'s phase {floor.get("skipped", 0)}'
    if ok(shell):
        others += f', the shell\'s {shell.get("skipped", 0)}'
    out = (f'- **Drops at {rate:.0f} Hz beyond the relay\'s** ({node["drops"]} of '
           f'{node["sent"]}, {100 * node["drops"] / node["sent"]:.2f} %, against '
           f'{floor["drops"]} for the relay: {node["drops"] - allowed:.0f} more than the '
           f'{allowed:.0f} allowed): they come in bursts, when the processes are kept off '
           'the CPUs: a target stalled for T loses about T × rate − 5 samples from its '
           'keep-last-5 queue, whatever it computes. The largest latency of the phase was '
           f'{node["latency_us"]["max"] / 1e3:.0f} ms (the relay\'s '
           f'{floor["latency_us"]["max"] / 1e3:.0f} ms), and the load process, on the same '
           f'machine, woke up more than a period late {node.get("skipped", 0)} times '
           f"during the node's phase ({others}).")
    if ok(shell):
        out += (" The node's own process with the relay's callback (shell) dropped "
                f'{shell["drops"]}.')
    cb = node.get('callback_us')
    if cb:
        out += (f' What is the node\'s: its callback takes {cb["mean"]:.0f} µs on average '
                f'(publish included) of the {1e6 / rate:.0f} µs period, so it has less '
                'slack than the relay to absorb shorter stalls.')
    return out


def _cpu_bound(results, node, floor, rate):
    """Explain the node's CPU against the relay's at ``rate``, split with the shell phase."""
    per_node, per_relay = cpu_us(node), cpu_us(floor)
    out = (f'- **CPU at {rate:.0f} Hz** ({node["cpu_percent"]:.1f} % against the relay\'s '
           f'{floor["cpu_percent"]:.1f} %, {node["cpu_percent"] / floor["cpu_percent"]:.2f}×, '
           f'{node["cpu_percent"] / floor["cpu_percent"] / CPU_RATIO:.2f}× the target; '
           f'{per_node:.0f} against {per_relay:.0f} µs of CPU per sample):')
    shell = phases_by(results, 'shell', rate, 'events')
    if ok(shell):
        per_shell = cpu_us(shell)
        out += (" the node's process with the relay's callback (shell) takes "
                f'{per_shell:.0f} µs per sample ({shell["cpu_percent"]:.1f} %), so the '
                'process itself (its executor, entities, timers) '
                + (f'adds {per_shell - per_relay:.0f} µs' if per_shell > per_relay else
                   f'costs nothing more (shell − relay: {per_shell - per_relay:.0f} µs)')
                + f' and serving the sample takes {per_node - per_shell:.0f} µs.')
    else:
        out += f' the node spends {per_node - per_relay:.0f} µs per sample more.'
    cb = node.get('callback_us')
    if cb:
        out += (f' Its callback takes {cb["mean"]:.0f} µs on average in the running process '
                '(wall clock, the publish included).')
    idle = compute_row(results, 'panda', 'stub, 1 ms idle', 'torques')
    out += (f' In process, the compute of ~/torques alone is {_torques_median(results)} µs '
            'warm' + (f' and {idle["node"]["median"]:.0f} µs after 1 ms of idle (cold caches, '
                      f'the floor rnea + friction {idle["bare"]["median"]:.0f} µs)' if idle
                      else '') + _efforts_note(results) + '.')
    prof = results['latency'].get('profile')
    if prof and prof.get('callback_calls'):
        calls = prof['callback_calls']
        out += (' Under cProfile (last section) the callback takes '
                f'{1e6 * prof["callback_s"] / calls:.0f} µs per sample, '
                f'{1e6 * prof["publish_s"] / calls:.0f} µs of it in `rcl_publish`, which the '
                'relay pays too; the rest is the Python and numpy work of the sample.')
    spread = _spread(results, rate, 'cpu')
    return out + (spread[0] if spread else '')


def _efforts_note(results):
    """Say what ~/torques alone costs in process when the messages carry efforts."""
    row = compute_row(results, EFFORTS, subscribed='torques')
    if row is None:
        return ''
    return (f'; {row["node"]["median"]:.1f} µs warm when the messages carry efforts, as the '
            'load sends them (each such sample also feeds the payload estimator)')


def _torques_median(results):
    row = compute_row(results, 'panda', subscribed='torques')
    return fmt(row['node']['median']) if row else '–'


def bounds(results, add):
    """Add one short note per figure that misses its target (its detail comes last)."""
    text = _bound_texts(results)
    if text:
        add("Notes on the misses (the whole analysis, with this run's numbers, is the last "
            'section):')
        add('')
        for line in text:
            add(_short(line))
        add('')


def bounds_in_full(results, add):
    """Explain what bounds each figure that misses its target, with this run's numbers."""
    text = _bound_texts(results)
    if text:
        add('## What bounds the figures that miss their targets, in full')
        add('')
        for line in text:
            add(line)
        add('')


def _bound_texts(results):
    text = []
    _compute_bounds(results, text)
    _latency_bounds(results, text)
    return text


def _short(line):
    """Return a bound's label and figures and its first sentence after them."""
    head, sep, rest = line.partition('): ')
    if not sep:
        return line
    sentence = rest.split('. ', 1)[0].rstrip('.')
    return f'{head}): {sentence}.'
