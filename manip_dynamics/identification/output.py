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


"""What dynamics_identify writes: identified.urdf, identified.yaml, and the check of both.

``identified.yaml`` is a params file keyed ``/**/dynamics_node:`` holding every value
the BASE files gave (the merged values, typed as the node types them), with the model
source replaced
(``urdf_path``: the identified URDF's absolute path, ``robot_description`` empty,
since it would win over ``urdf_path``; ``robot_model`` stays, ``urdf_path`` wins over
it) and the identified friction. :func:`served_check` loads it exactly as the node
would (:func:`~manip_dynamics.node.config.load_config`) and compares the torques of the
served model with the fitted parameters: the written files must serve the fit.
"""

from typing import Any
from typing import Dict
from typing import List
from typing import Optional

import numpy as np
import yaml

from manip_dynamics.identification.errors import IdentificationError
from manip_dynamics.identification.pipeline import Identification
from manip_dynamics.identification.urdf_writer import at_com
from manip_dynamics.identification.urdf_writer import write_identified_urdf
from manip_dynamics.node.config import load_config
from manip_dynamics.node.schema import Schema

#: Largest difference between served and fitted torques, relative to the largest torque.
SERVED_TOLERANCE = 1e-6
#: Held-out samples compared by :func:`served_check`.
CHECKED_SAMPLES = 300


def identified_urdf(identification: Identification) -> str:
    """Return the identified URDF text (:mod:`~manip_dynamics.identification.urdf_writer`)."""
    model = identification.config.model
    n = model.n
    return write_identified_urdf(model.urdf, model.joint_names,
                                 identification.consistent.pi[:10 * n])


def identified_values(identification: Identification, urdf_path: str) -> Dict[str, Any]:
    """Return the identified configuration's values ({dotted name: value}, module doc)."""
    n = identification.regressor.n
    pi = identification.consistent.pi
    schema = Schema()
    values = {}
    for name, value in identification.config.values.items():
        spec = schema.spec(name)
        if spec is not None and value is not None:
            # As the node typed them: doubles stay doubles whatever the YAML wrote.
            typed = spec.typed(value)
            value = list(typed) if isinstance(typed, tuple) else typed
        values[name] = value
    values['robot_description'] = ''
    values['urdf_path'] = urdf_path
    values['friction.viscous'] = [float(x) for x in pi[10 * n:11 * n]]
    values['friction.coulomb'] = [float(x) for x in pi[11 * n:]]
    return values


def nested(values: Dict[str, Any]) -> Dict[str, Any]:
    """Return {dotted name: value} as nested mappings (the form params files use)."""
    out: Dict[str, Any] = {}
    for name, value in values.items():
        parts = name.split('.')
        node = out
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return out


def params_yaml(values: Dict[str, Any], comment: str = '') -> str:
    """Return a params file for dynamics_node in any namespace holding ``values``."""
    header = ''.join(f'# {line}\n' if line else '#\n' for line in comment.splitlines())
    body = yaml.safe_dump({'/**/dynamics_node': {'ros__parameters': nested(values)}},
                          default_flow_style=None, sort_keys=False, width=99,
                          allow_unicode=True)
    return header + body


def served_check(identification: Identification, yaml_path: str,
                 urdf_path: Optional[str] = None) -> float:
    """Load the written configuration as the node would; return its largest torque misfit.

    The served model's torques (:meth:`DynamicsModel.compute` with its friction) are
    compared with the fitted parameters' (the regressor with the node's sign model) on
    held-out samples.

    Args:
        identification: The identification.
        yaml_path: The written identified.yaml.
        urdf_path: Where identified.urdf is now, if not yet where the file says.

    Returns:
        The largest |difference| [N·m].

    Raises:
        IdentificationError: the files do not load, or serve other torques than the fit
            (``input_error`` False).
    """
    overrides = {'urdf_path': urdf_path} if urdf_path else None
    try:
        served = load_config([yaml_path], identification.config.fqn, overrides)
    except Exception as err:  # noqa: B902 - any failure to load is the same failure
        raise IdentificationError(f'the written identified.yaml does not load as the node '
                                  f'would load it: {err}', input_error=False) from err
    samples = identification.held_out
    step = max(1, samples.count // CHECKED_SAMPLES)
    q, qd, qdd = samples.q[::step], samples.qd[::step], samples.qdd[::step]
    regressor = identification.regressor
    Y = regressor.stack(q, qd, qdd)
    fitted = regressor.torques(Y, identification.consistent.pi, qdd)
    tau = np.empty_like(q)
    for k in range(q.shape[0]):
        terms: Any = served.model.compute(q[k], qd[k], qdd[k], friction=served.friction)
        tau[k] = terms.tau
    misfit = float(np.max(np.abs(tau - fitted)))
    scale = max(1.0, float(np.max(np.abs(fitted))))
    if not misfit <= SERVED_TOLERANCE * scale:
        raise IdentificationError(
            f'the written identified.urdf and identified.yaml serve torques {misfit:.3g} N·m '
            'away from the fit; nothing is written', input_error=False)
    return misfit


def changes(identification: Identification) -> List[Dict[str, Any]]:
    """Return per body: nominal and identified mass, CoM and principal moments at the CoM."""
    n = identification.regressor.n
    out = []
    for i in range(n):
        row: Dict[str, Any] = {'joint': identification.regressor.joint_names[i]}
        for key, pi in (('nominal', identification.regressor.nominal),
                        ('identified', identification.consistent.pi)):
            params = pi[10 * i:10 * i + 10]
            if params[0] > 0.0:
                m, c, inertia = at_com(params)
                row[key] = (m, c, np.linalg.eigvalsh(inertia))
            else:
                row[key] = (float(params[0]), np.zeros(3), np.zeros(3))
        out.append(row)
    return out
