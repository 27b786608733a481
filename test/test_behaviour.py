"""What the package computes does not change under a refactoring: the outputs of the commands
a user runs, byte for byte, against those recorded from the code before it.

    python test/test_behaviour.py --write    # record this numeric stack's outputs anew

Recorded: a short lock-step ``multileg demo``, each topic of each gait's bag message for
message (``run_parameters``, which each node publishes, sorted) (its stamps are simulated time,
so the bytes repeat; they are the same on every numeric stack recorded), and its metrics.json;
``multileg reproduce``'s metrics.json; a sweep's CSV table; ``multileg critical`` with a
bracket (value, type and mode). The last three differ in the last bits between numeric stacks
(numpy, scipy, numba) and between the CPUs numba compiles for (its LLVM vectorises by the CPU's
features), so they are recorded per stack and CPU (``per_cpu``, keyed by the stack and numba's
host CPU name) and compared byte for byte there. On a CPU or a stack not recorded they must
agree to 1e-9 with the stack's first record (``per_stack``), or with the first stack's; --write
checks that agreement before it records a new CPU.
"""

import hashlib
import json
from pathlib import Path
import sys

import numba
import numpy as np
import pytest
import scipy

import helpers
from helpers import fresh_domain_id

REFERENCE = Path(__file__).resolve().parent / 'data' / 'behaviour.json'
GAITS = ('constant', 'direct', 'retrograde')
SWEEP = ['--axis', 'phase_lag=-0.6:0.6:3', '--axis', 'k=1,1.5', '--t-end', '40']
CRITICAL = ['--gait', 'direct', '--param', 'k', '--bracket', '1,2']


def multileg(*args):
    """:func:`helpers.multileg`, which must succeed."""
    result = helpers.multileg(*args, timeout=1200)
    assert result.returncode == 0, result.stderr
    return result


def digest(data):
    return hashlib.sha256(data).hexdigest()


# Topics that several nodes publish: the order in which a recorder hears their messages is
# the order it discovered the nodes in, so their digest is over the messages sorted.
SEVERAL_PUBLISHERS = {'run_parameters'}


def bag_digests(bag):
    """Per topic: the number of messages and the digest of their bytes in order."""
    from rosbags.rosbag2 import Reader
    messages = {}
    with Reader(bag) as reader:
        for connection, _, raw in reader.messages():
            messages.setdefault(connection.topic.lstrip('/'), []).append(bytes(raw))
    return {topic: [len(raws), digest(b''.join(sorted(raws) if topic in SEVERAL_PUBLISHERS
                                               else raws))]
            for topic, raws in sorted(messages.items())}


def numeric_stack():
    return f'numpy {np.__version__}, scipy {scipy.__version__}, numba {numba.__version__}'


def stack_on_this_cpu():
    import llvmlite.binding
    return f'{numeric_stack()} on {llvmlite.binding.get_host_cpu_name()}'


def assert_close(outputs, expected):
    assert sorted(outputs) == sorted(expected)
    for name, text in outputs.items():
        np.testing.assert_allclose(numbers(text), numbers(expected[name]), rtol=1e-9,
                                   atol=1e-12, err_msg=name)


def reproduce(out):
    """``multileg reproduce``'s metrics (the session's one run with every default)."""
    result, out = helpers.paper_reproduction()
    assert result.returncode == 0, result.stderr
    return {'metrics.json': (out / 'metrics.json').read_text()}


def lock_step_demo(out):
    multileg('demo', '--out', out, '--t-end', '20', '--domain-id', fresh_domain_id(3))
    recorded = {gait: bag_digests(out / gait) for gait in GAITS}
    recorded['metrics.json'] = digest((out / 'metrics.json').read_bytes())
    return recorded


def sweep(out):
    multileg('sweep', *SWEEP, '--out', out)
    return {name.name: name.read_text() for name in sorted(out.glob('*.csv'))}


def critical(out):
    multileg('critical', *CRITICAL, '--json', out / 'critical.json')
    return {'critical.json': (out / 'critical.json').read_text()}


# The example controllers (their compiled forms are held to these in test_controllers).
CONTROLLERS = {
    'head_speed': 'multileg_ros.example_controllers.head_speed:HeadSpeedPI',
    'phase_feedback': 'multileg_ros.example_controllers.phase_feedback:PhaseFeedbackGait'}


def closed_loop(out):
    """``multileg simulate --controller`` of each example controller: metrics and every 20th
    sample of the trajectory (time, q, qd, forces)."""
    recorded = {}
    for name, spec in CONTROLLERS.items():
        multileg('simulate', '--controller', spec, '--form', 'python', '--t-end', '30',
                 '--perturbation', '1e-3', '--out', out / name)
        with np.load(out / name / 'trajectory.npz') as trajectory:
            samples = {key: trajectory[key][::20].tolist()
                       for key in ('time', 'q', 'qd', 'forces')}
        recorded[f'{name}/metrics.json'] = (out / name / 'metrics.json').read_text()
        recorded[f'{name}/trajectory.json'] = json.dumps(samples)
    return recorded


SAME_ON_EVERY_STACK = {'lock_step_demo': lock_step_demo}
PER_STACK = {'reproduce': reproduce, 'sweep': sweep, 'critical': critical,
             'closed_loop': closed_loop}


def numbers(text):
    """The numbers of a JSON or CSV text, in order."""
    try:
        return np.array(list(_json_numbers(json.loads(text))))
    except json.JSONDecodeError:
        return np.genfromtxt(text.splitlines(), delimiter=',', skip_header=1).ravel()


def _json_numbers(value):
    if isinstance(value, dict):
        for key in sorted(value):
            yield from _json_numbers(value[key])
    elif isinstance(value, list):
        for item in value:
            yield from _json_numbers(item)
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        yield float(value)


@pytest.mark.slow
@pytest.mark.parametrize('case', sorted(SAME_ON_EVERY_STACK))
def test_bags_equal_those_recorded_before(case, tmp_path):
    expected = json.loads(REFERENCE.read_text())['every_stack'][case]
    assert SAME_ON_EVERY_STACK[case](tmp_path) == expected


@pytest.mark.quick
@pytest.mark.parametrize('case', sorted(PER_STACK))
def test_outputs_equal_those_recorded_before(case, tmp_path):
    reference = json.loads(REFERENCE.read_text())
    stacks, per_cpu = reference['per_stack'], reference.get('per_cpu', {})
    outputs = PER_STACK[case](tmp_path)
    if case in per_cpu.get(stack_on_this_cpu(), {}):
        assert outputs == per_cpu[stack_on_this_cpu()][case]
    assert_close(outputs, stacks.get(numeric_stack(), next(iter(stacks.values())))[case])


if __name__ == '__main__':
    import tempfile
    if sys.argv[1:] != ['--write']:
        raise SystemExit('usage: python test/test_behaviour.py --write')
    reference = (json.loads(REFERENCE.read_text()) if REFERENCE.exists()
                 else {'every_stack': {}, 'per_stack': {}})
    for name, case in SAME_ON_EVERY_STACK.items():
        with tempfile.TemporaryDirectory() as directory:
            outputs = case(Path(directory))
        if reference['every_stack'].setdefault(name, outputs) != outputs:
            raise SystemExit(f'{name} differs from its record on another stack')
    stack_records = reference['per_stack'].setdefault(numeric_stack(), {})
    cpu_records = reference.setdefault('per_cpu', {}).setdefault(stack_on_this_cpu(), {})
    for name, case in PER_STACK.items():
        with tempfile.TemporaryDirectory() as directory:
            outputs = case(Path(directory))
        assert_close(outputs, stack_records.setdefault(name, outputs))
        cpu_records[name] = outputs
        print(name, 'recorded for', stack_on_this_cpu(), flush=True)
    REFERENCE.parent.mkdir(exist_ok=True)
    REFERENCE.write_text(json.dumps(reference, indent=1, sort_keys=True) + '\n')
