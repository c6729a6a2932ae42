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


"""dynamics_identify end to end on a simulated arm the tool knows nothing of.

The bag is the simulated Panda's (:mod:`manip_dynamics.demo.simulated_arm`: inertials
perturbed, friction the configuration lacks, sensor noise), its JointState messages
carrying the fingers too, in another order, beside other topics. The identified model
is judged against the arm's truth by routes independent of the tool: the node's own
model loaded from identified.yaml on a motion the bag never had, the momentum
observer fed the arm's measured samples, and a real dynamics_node started with it.
"""

import contextlib
import io
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import types
import xml.etree.ElementTree as ElementTree

import numpy as np
import pytest
import yaml

from checks import assert_allclose
import identification_data as data
from manip_dynamics.core.observer import MomentumObserver
from manip_dynamics.identification import consistent
from manip_dynamics.identification.errors import IdentificationError
from manip_dynamics.identification.urdf_writer import at_com
from manip_dynamics.node.config import load_config
from manip_dynamics.tools import identify
from ros_harness import joint_state
from ros_harness import Session

JOINTS = tuple(f'panda_joint{i}' for i in range(1, 8))
ORDER = ['panda_finger_joint1'] + list(JOINTS[::-1]) + ['panda_finger_joint2']


def run(*args):
    """Run dynamics_identify in process; return (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = identify.main([str(a) for a in args])
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope='module')
def result(tmp_path_factory):
    """One identification of the simulated arm (seed 1)."""
    root = tmp_path_factory.mktemp('identify')
    bag = data.bag(root / 'bag', duration=24.0, rate=250.0, names=ORDER, extra=data.FINGERS,
                   other_topics=True)
    out = root / 'out'
    code, stdout, stderr = run('--params-file', data.PANDA, '--bag', bag, '--output-dir', out)
    assert code == 0, stderr
    return types.SimpleNamespace(root=root, bag=bag, out=out, stdout=stdout,
                                 report=(out / 'report.md').read_text(),
                                 config=load_config([str(out / 'identified.yaml')]),
                                 nominal=load_config([data.PANDA]), arm=data.arm(noise=False))


def test_outputs_and_summary(result):
    """OUT holds the four files, and nothing else is left beside it."""
    assert sorted(os.listdir(result.out)) == sorted(identify.OUTPUTS)
    assert sorted(os.listdir(result.root)) == ['bag', 'out']
    assert 'serve it: dynamics_node --ros-args --params-file' in result.stdout
    assert re.search(r'panda_joint2 +\d+\.\d+ +\d+\.\d+', result.stdout)


def test_held_out_error_of_the_report(result):
    """The report's held-out error: <= 0.3 % and <= 0.1 x the nominal's."""
    found = re.search(r'nominal \*\*([\d.]+) %\*\*, identified \*\*([\d.]+) %\*\*',
                      result.report)
    nominal, identified = float(found.group(1)), float(found.group(2))
    assert identified <= 0.3 and identified <= 0.1 * nominal, (nominal, identified)


def test_identified_model_predicts_an_unseen_motion(result):
    """The served model (identified.yaml, node's loader) vs the truth, on other motion."""
    q, qd, qdd = data.held_out_motion(result.nominal.model)
    truth = data.torques(result.arm.model, result.arm.friction, q, qd, qdd)
    identified = data.relative_error(data.torques(result.config.model, result.config.friction,
                                                  q, qd, qdd), truth)
    nominal = data.relative_error(data.torques(result.nominal.model, result.nominal.friction,
                                               q, qd, qdd), truth)
    assert identified <= 0.003 and identified <= 0.1 * nominal, (identified, nominal)


def test_friction_within_15_percent(result):
    """Every joint's F_v and F_s within 15 % of the arm's."""
    friction, truth = result.config.friction, result.arm.friction
    assert_allclose(friction.viscous / truth.viscous, np.ones(7), 0.15, 'F_v / true')
    assert_allclose(friction.coulomb / truth.coulomb, np.ones(7), 0.15, 'F_s / true')
    assert friction.sign_epsilon == result.nominal.friction.sign_epsilon


def test_identified_urdf_is_physically_consistent(result):
    """Each moving link: mass > 0, inertia at the CoM PD within the triangle inequalities."""
    root = ElementTree.parse(result.out / 'identified.urdf').getroot()
    links = {link.get('name'): link for link in root.iter('link')}
    for i in range(1, 8):
        inertial = links[f'panda_link{i}'].find('inertial')
        mass = float(inertial.find('mass').get('value'))
        values = [float(inertial.find('inertia').get(k))
                  for k in ('ixx', 'ixy', 'ixz', 'iyy', 'iyz', 'izz')]
        ixx, ixy, ixz, iyy, iyz, izz = values
        moments = np.linalg.eigvalsh([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        assert mass > 0.0 and moments[0] > 0.0 and moments[0] + moments[1] > moments[2], i
    assert float(links['panda_hand'].find('inertial/mass').get('value')) == 0.0
    n = 7
    model = result.config.model
    pm = model.pinocchio_model
    for i in range(1, n + 1):
        params = np.asarray(pm.inertias[i].toDynamicParameters())
        assert not consistent.link_problems(params), i
        m, _, _ = at_com(params)
        assert m > 0.0


def test_identified_yaml_is_base_with_the_identified_model(result):
    """urdf_path absolute, robot_description empty, friction identified, the rest BASE's."""
    text = (result.out / 'identified.yaml').read_text()
    document = yaml.safe_load(text)
    assert list(document) == ['/**/dynamics_node']
    values = result.config.values
    assert values['urdf_path'] == str(result.out / 'identified.urdf')
    assert os.path.isabs(values['urdf_path']) and values['robot_description'] == ''
    base = result.nominal.values
    for name, value in base.items():
        assert values[name] == value, name
    assert set(values) - set(base) == {'urdf_path', 'robot_description', 'friction.viscous',
                                       'friction.coulomb'}
    assert result.config.model.joint_names == JOINTS
    assert result.config.model.end_effector_frame == 'panda_hand'


def phantom(config, seconds=4.0, rate=250.0, gain=50.0, noise=True):
    """Return the largest |external torque| the observer reports for free motion.

    The samples are the simulated arm's (seed 1) along a motion unlike the excitation,
    measured by its noisy sensors or exactly; the observer (the node's default gain)
    uses ``config``'s model.
    """
    from manip_dynamics.tools.demo_motion import SinusoidTrajectory

    trajectory = SinusoidTrajectory.from_model(config.model, fill=0.5, max_amplitude=0.8,
                                               frequency=0.15)
    t = np.arange(0.0, seconds, 1.0 / rate)
    q, qd, qdd = trajectory.sample(t)
    arm = data.arm(noise=noise)
    q, qd, tau = arm.measure(q, qd, arm.torques(q, qd, qdd), np.random.default_rng(3))
    observer = MomentumObserver(7, gain)
    worst = 0.0
    for k in range(t.size):
        terms = config.model.compute(q[k], qd[k], friction=config.friction)
        e = observer.update(t[k], qd[k], tau[k], terms.B, terms.C, terms.g, terms.friction)
        if t[k] > 1.0:  # after the observer's start (20 time constants)
            worst = max(worst, float(np.abs(e).max()))
    return worst


def test_observer_phantom(result):
    """Nobody touches the arm: the identified model's observer stays <= 0.5 N·m.

    With exact samples the phantom is the model's error alone. With the sensors' noise
    the observer passes noise at any model (K_O s_qd |B_i,:|, see core/observer.py):
    there the identified model must add nothing to what the true arm's model shows.
    """
    truth = types.SimpleNamespace(model=result.arm.model, friction=result.arm.friction)
    nominal = phantom(result.nominal, noise=False)
    identified = phantom(result.config, noise=False)
    assert identified <= 0.5 and nominal > 1.0, (identified, nominal)
    floor = phantom(truth)
    identified = phantom(result.config)
    assert identified <= floor + 0.05, (identified, floor)


def test_dynamics_node_serves_the_identified_model(result):
    """A real dynamics_node started with identified.yaml publishes its torques."""
    session = Session(None, params_file=str(result.out / 'identified.yaml'),
                      outputs=('torques',))
    try:
        q, qd = np.linspace(-0.5, 0.5, 7), np.linspace(0.3, -0.3, 7)
        session.publish_until_output(joint_state(list(JOINTS), q, qd))
        session.states.publish(joint_state(list(JOINTS), q, qd, stamp=(40, 0)))
        answers = session.outputs('torques')
        session.probe.spin_until(lambda: any(m.header.stamp.sec == 40 for m in answers),
                                 10.0, '~/torques', session.node)
        effort = [m for m in answers if m.header.stamp.sec == 40][0].effort
        expected = result.config.model.compute(q, qd, friction=result.config.friction).tau
        assert_allclose(effort, expected, 1e-9, '~/torques')
        truth = result.arm.model.compute(q, qd, friction=result.arm.friction).tau
        assert_allclose(effort, truth, 0.05, '~/torques vs the true arm')
    finally:
        assert session.close() == 0


def test_report_contents(result):
    """Per-joint table, the condition number, named base parameters, hashes, versions."""
    report = result.report
    for joint in JOINTS:
        assert re.search(rf'\| {joint} \| [\d.]+ \| [-\d.]+ \| [\d.e-]+ \| [\d.]+ \|', report)
    assert re.search(r'Condition number .*\*\*\d', report)
    assert '`Izz_1 + Iyy_2`' in report and '`m_1`' in report
    assert 'link 7 (with everything fixed to it) and a payload' in report
    bag_hash = re.search(rf'`{re.escape(str(result.bag))}` \| ([0-9a-f]{{64}})', report)
    assert bag_hash
    assert re.search(r'`identified.urdf` \| [0-9a-f]{64}', report)
    assert 'pin 4.1.0' in report and 'cvxpy' in report and 'rosbags' in report
    assert '![measured and predicted torques of the held-out part](identification.png)' in report
    assert (result.out / 'identification.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_validation_bag_and_a_window(result, tmp_path):
    """--validate evaluates on a second bag; --start/--end fit a window only."""
    other = data.bag(tmp_path / 'other', seed=1, duration=12.0, rate=250.0, motion_seed=8)
    out = tmp_path / 'out'
    code, stdout, stderr = run('--params-file', data.PANDA, '--bag', result.bag,
                               '--output-dir', out, '--validate', other, '--start', '2',
                               '--end', '22')
    assert code == 0, stderr
    report = (out / 'report.md').read_text()
    assert f'Held out: the validation bag {other}' in report
    assert '5001 joint-state samples used over 20.0 s' in report  # 250 Hz, both ends
    umask = os.umask(0)
    os.umask(umask)
    assert os.stat(out).st_mode & 0o777 == 0o777 & ~umask, 'OUT as a new directory is'


def error_of(*args):
    """Run the tool expecting a failure; return (exit code, the one stderr line)."""
    code, stdout, stderr = run(*args)
    lines = stderr.strip().splitlines()
    assert code != 0 and len(lines) == 1 and lines[0].startswith('dynamics_identify: '), stderr
    assert 'Traceback' not in stderr
    return code, lines[0]


@pytest.fixture(scope='module')
def still(tmp_path_factory):
    """A bag in which joint 7 never moves."""
    root = tmp_path_factory.mktemp('still')

    class Still:
        def sample(self, t):
            q, qd, qdd = data.motion().sample(t)
            q[..., 6], qd[..., 6], qdd[..., 6] = 0.3, 0.0, 0.0
            return q, qd, qdd

    from manip_dynamics.demo.simulated_arm import write_bag
    write_bag(data.arm(), Still(), str(root / 'bag'), 250.0, 16.0)
    return root / 'bag'


def test_every_input_error_is_one_line_and_writes_nothing(result, tmp_path, still):
    """Not a bag, no such topic, no efforts, joints missing, too few samples, no excitation."""
    from manip_dynamics.identification.bag import BagWriter

    out = tmp_path / 'out'
    text = tmp_path / 'notes.txt'
    text.write_text('not a bag')
    with BagWriter(str(tmp_path / 'no_effort')) as writer:
        for k in range(100):
            writer.write('/joint_states', k, writer.joint_state(k * 4_000_000, JOINTS,
                                                                [0.1] * 7, [0.0] * 7, []))
    short = data.bag(tmp_path / 'short', duration=1.5, rate=250.0)
    cases = [
        (['--bag', text], 'not a rosbag2'),
        (['--bag', tmp_path / 'nothing'], 'no such file or directory'),
        (['--bag', result.bag, '--topic', '/arm/joint_states'],
         'its JointState topics: /gripper/joint_states, /joint_states'),
        (['--bag', tmp_path / 'no_effort'], 'no efforts'),
        (['--bag', result.bag, '--topic', '/gripper/joint_states'], 'joints missing'),
        (['--bag', short], 'too few samples'),
        (['--bag', still], 'do not excite the parameters.*fv_7.*dynamics_excitation'),
        (['--bag', result.bag, '--start', '30'], 'too few samples on /joint_states between'),
    ]
    for args, match in cases:
        code, line = error_of('--params-file', data.PANDA, '--output-dir', out, *args)
        assert code == 2 and re.search(match, line), (args, line)
        assert not out.exists(), args
        assert not [p for p in os.listdir(tmp_path) if p.startswith('.out')], args
    code, line = error_of('--params-file', text, '--bag', result.bag, '--output-dir', out)
    assert code == 2 and '--params-file' in line


def test_a_fit_that_cannot_be_made_consistent_fails_and_keeps_the_old_result(
        result, tmp_path, monkeypatch):
    """No consistent fit: exit 1, one line, the previous OUT untouched."""
    out = tmp_path / 'out'
    shutil.copytree(result.out, out)
    before = {name: (out / name).read_bytes() for name in identify.OUTPUTS}

    def fail(*args, **kwargs):
        raise IdentificationError('no physically consistent fit was reached (solver status '
                                  'infeasible)', input_error=False)

    monkeypatch.setattr('manip_dynamics.identification.pipeline.consistent_parameters', fail)
    code, line = error_of('--params-file', data.PANDA, '--bag', result.bag, '--output-dir', out)
    assert code == 1 and 'no physically consistent fit' in line
    assert {name: (out / name).read_bytes() for name in identify.OUTPUTS} == before
    assert sorted(os.listdir(tmp_path)) == ['out']


def test_output_dir_with_other_files_is_refused(result, tmp_path):
    """A directory holding files of its own is not overwritten."""
    out = tmp_path / 'mine'
    out.mkdir()
    (out / 'thesis.tex').write_text('precious')
    code, line = error_of('--params-file', data.PANDA, '--bag', result.bag, '--output-dir', out)
    assert code == 2 and 'holds other files' in line
    assert os.listdir(out) == ['thesis.tex']


def test_console_script_exit_code_and_no_traceback(tmp_path):
    """The installed dynamics_identify: exit 2 and one line for a bad bag."""
    script = os.path.join(os.path.dirname(sys.executable), 'dynamics_identify')
    done = subprocess.run([script, '--params-file', data.PANDA, '--bag', str(tmp_path),
                           '--output-dir', str(tmp_path / 'out')],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and done.stdout == ''
    assert done.stderr.count('\n') == 1 and 'not a rosbag2' in done.stderr


def handles_sigterm(pid):
    """Say whether process ``pid`` has a SIGTERM handler of its own (Linux /proc)."""
    try:
        with open(f'/proc/{pid}/status', encoding='ascii') as stream:
            caught = next(line for line in stream if line.startswith('SigCgt:'))
    except (OSError, StopIteration):
        return False
    return bool(int(caught.split()[1], 16) >> (signal.SIGTERM - 1) & 1)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_the_console_script_with_one_line(result, tmp_path, sig):
    """Ctrl-C or SIGTERM, while its modules load or while it works: exit 130, one line,
    no traceback, nothing left beside OUT."""
    script = os.path.join(os.path.dirname(sys.executable), 'dynamics_identify')
    tool = subprocess.Popen([script, '--params-file', data.PANDA, '--bag', str(result.bag),
                             '--output-dir', str(tmp_path / 'out')],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30.0
        while not handles_sigterm(tool.pid) and time.monotonic() < deadline:
            time.sleep(0.01)  # the interpreter starts; then the tool's handler is set
        tool.send_signal(sig)
        stdout, stderr = tool.communicate(timeout=60)
    finally:
        if tool.poll() is None:
            tool.kill()
            tool.wait()
    assert tool.returncode == 130, (stdout, stderr)
    assert stderr == 'dynamics_identify: interrupted; nothing written\n', stderr
    assert os.listdir(tmp_path) == []


def test_an_interrupt_while_writing_leaves_nothing_beside_out(result, tmp_path, monkeypatch):
    """The files are written into a temporary directory beside OUT, removed on a Ctrl-C."""
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(identify, 'figure', interrupted)
    code, stdout, stderr = run('--params-file', data.PANDA, '--bag', result.bag,
                               '--output-dir', tmp_path / 'out')
    assert code == 130 and stderr == 'dynamics_identify: interrupted; nothing written\n'
    assert os.listdir(tmp_path) == []
