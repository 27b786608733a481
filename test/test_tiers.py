"""Every test carries exactly one tier; a test that carries none or two fails, and a run says
what each tier cost."""

from pathlib import Path
import re

import pytest

pytestmark = pytest.mark.quick

INI = (Path(__file__).resolve().parent.parent / 'pytest.ini').read_text()
# The suite's own settings for a probe suite in pytester's directory, run in this process.
PROBE_INI = INI.replace('testpaths = test\n', '')
PROBE_ARGS = ('-p', 'tiers', '-n', '0')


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
    pytester.makeconftest('''
        import pytest

        @pytest.hookimpl(hookwrapper=True)
        def pytest_runtest_makereport(item, call):
            outcome = yield
            outcome.get_result().duration = 4.0 if item.name == 'test_long' else 0.0
        ''')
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
