"""Every test carries exactly one tier; a test that carries none or two fails, and a run says
what each tier cost."""

import json
import os
from pathlib import Path
import re

import pytest

import tiers

pytestmark = pytest.mark.quick

INI = (Path(__file__).resolve().parent.parent / 'pytest.ini').read_text()
# The suite's own settings for a probe suite in pytester's directory, run in this process.
PROBE_INI = INI.replace('testpaths = test\n', '')
PROBE_ARGS = ('-p', 'tiers', '-n', '0')
# A probe conftest that sets the time [s] each phase of a test reports: PROBE_PHASE_S (JSON)
# names a time per test, '*' for the others (else 0).
TIMED_CONFTEST = '''
    import json
    import os

    import pytest

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_makereport(item, call):
        outcome = yield
        seconds = json.loads(os.environ['PROBE_PHASE_S'])
        outcome.get_result().duration = seconds.get(item.name, seconds.get('*', 0.0))
'''
# A probe file of three quick tests.
THREE_QUICK_TESTS = '''
    import pytest

    pytestmark = pytest.mark.quick

    def test_a():
        pass

    def test_b():
        pass

    def test_c():
        pass
'''


def test_a_test_without_a_tier_or_with_two_fails_and_each_tier_is_timed(pytester,
                                                                          monkeypatch):
    monkeypatch.delenv('MULTILEG_TIER_REPORT', raising=False)
    pytester.makeini(PROBE_INI)
    pytester.makepyfile(test_probe='''
        import pytest

        @pytest.mark.quick
        def test_one_tier():
            pass

        def test_no_tier():
            pass

        @pytest.mark.quick
        @pytest.mark.slow
        def test_two_tiers():
            pass
        ''')
    report = pytester.path / 'tiers.txt'
    monkeypatch.setenv('MULTILEG_TIER_REPORT', str(report))
    result = pytester.runpytest_inprocess(*PROBE_ARGS)
    result.assert_outcomes(passed=1, errors=2)
    result.stdout.re_match_lines([
        '.*' + re.escape('test_no_tier carries tier marker(s) none: give it exactly one of '
                         'quick, nodes, slow'),
        '.*' + re.escape("test_two_tiers carries tier marker(s) ['quick', 'slow']")])
    assert report.read_text().splitlines()[0].startswith('tier quick: 1 tests, ')
    assert 'tier untiered: 2 tests' in report.read_text()


def test_the_summary_names_the_nodes_tests_that_took_too_long(pytester, monkeypatch):
    """The summary's limit against the times the reports carry, set by the probe's conftest
    (each phase of test_long 4 s, 12 s in all; test_short none): no verdict on this machine's
    speed."""
    monkeypatch.delenv('MULTILEG_TIER_REPORT', raising=False)
    pytester.makeini(PROBE_INI)
    pytester.makeconftest(TIMED_CONFTEST)
    monkeypatch.setenv('PROBE_PHASE_S', json.dumps({'test_long': 4.0}))
    pytester.makepyfile(test_probe='''
        import pytest

        @pytest.mark.nodes
        def test_long():
            pass

        @pytest.mark.nodes
        def test_short():
            pass
        ''')
    result = pytester.runpytest_inprocess(*PROBE_ARGS)
    result.assert_outcomes(passed=2)
    result.stdout.re_match_lines([r'tier nodes: 2 tests, 12\.0 s',
                                  r'nodes tests over 10 s: 1 of 2 \(slowest: '
                                  r'test_probe\.py::test_long 12\.0 s\)'])


def test_an_unknown_marker_is_an_error(pytester):
    pytester.makeini(PROBE_INI)
    pytester.makepyfile(test_probe='''
        import pytest

        @pytest.mark.quik
        def test_misspelt():
            pass
        ''')
    result = pytester.runpytest_inprocess(*PROBE_ARGS)
    assert result.ret != 0
    result.stdout.fnmatch_lines(["*'quik' not found in `markers` configuration option*"])


def test_the_files_go_out_longest_first_by_their_last_times_else_by_their_tiers(pytester):
    import tiers
    pytester.makeini(PROBE_INI)
    pytester.makepyfile(test_many_quick=THREE_QUICK_TESTS, test_one_slow='''
        import pytest

        @pytest.mark.slow
        def test_long():
            pass
        ''')
    items, _ = pytester.inline_genitems()

    def order(seconds):
        tiers.files_longest_first(items, seconds)
        return [item.nodeid for item in items]

    quick = ['test_many_quick.py::test_a', 'test_many_quick.py::test_b',
             'test_many_quick.py::test_c']
    slow = ['test_one_slow.py::test_long']
    # Guessed: 10 s against 3 x 0.3 s.
    assert order({}) == slow + quick
    # Measured against guessed: 3 x 4 s against 10 s, and 5 s against 3 x 0.3 s.
    assert order(dict.fromkeys(quick, 4.0)) == quick + slow
    assert order(dict.fromkeys(slow, 5.0)) == slow + quick
    # Measured: 3 x 2 s against 5 s.
    assert order({**dict.fromkeys(quick, 2.0), **dict.fromkeys(slow, 5.0)}) == quick + slow


def test_a_run_keeps_each_tests_time_in_the_cache_for_the_next_runs_order(pytester,
                                                                           monkeypatch):
    """Times set on the reports by the probe's conftest; a later run that selects one test
    replaces that test's time and keeps the others'."""
    import tiers
    monkeypatch.delenv('MULTILEG_TIER_REPORT', raising=False)
    pytester.makeini(PROBE_INI)
    pytester.makeconftest(TIMED_CONFTEST)
    pytester.makepyfile(test_probe=THREE_QUICK_TESTS)
    kept = pytester.path / '.pytest_cache' / 'v' / tiers.SECONDS_KEY
    monkeypatch.setenv('PROBE_PHASE_S', json.dumps({'*': 1.0}))
    pytester.runpytest_inprocess(*PROBE_ARGS).assert_outcomes(passed=3)
    assert json.loads(kept.read_text()) == {f'test_probe.py::test_{name}': 3.0 for name in 'abc'}
    monkeypatch.setenv('PROBE_PHASE_S', json.dumps({'*': 0.5}))
    pytester.runpytest_inprocess(*PROBE_ARGS, '-k', 'test_b').assert_outcomes(passed=1)
    assert json.loads(kept.read_text()) == {'test_probe.py::test_a': 3.0,
                                            'test_probe.py::test_b': 1.5,
                                            'test_probe.py::test_c': 3.0}


def test_auto_starts_a_worker_per_core_and_one_more_unless_the_environment_says(pytester,
                                                                                monkeypatch):
    monkeypatch.delenv('PYTEST_XDIST_AUTO_NUM_WORKERS', raising=False)
    monkeypatch.setattr(os, 'sched_getaffinity', lambda pid: {0, 1})
    workers = {selection: tiers.pytest_xdist_auto_num_workers(pytester.parseconfig(*selection))
               for selection in [(), ('-m', 'quick'), ('-m', 'nodes'), ('-m', 'not slow')]}
    assert workers == {(): 3, ('-m', 'quick'): 2, ('-m', 'nodes'): 3, ('-m', 'not slow'): 3}
    monkeypatch.setenv('PYTEST_XDIST_AUTO_NUM_WORKERS', '1')
    assert tiers.pytest_xdist_auto_num_workers(pytester.parseconfig()) is None
