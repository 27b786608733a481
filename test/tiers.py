"""The suite's tiers (pytest.ini describes them): every test carries exactly one, and the time
of each tier is summed and printed at the end of a run (and, where ``MULTILEG_TIER_REPORT``
names a file, written there: ``.ci/run`` prints it for each environment), with the ``nodes``
tests that took longer than a ``nodes`` test should."""

import collections
import os
from pathlib import Path

import pytest

# In the order the summary prints them.
TIERS = ('quick', 'nodes', 'slow')
# A nodes test should take under this [s] (pytest.ini); the summary names those that did not.
# Reported, not failed: a test's time on a shared machine is no verdict on what it tests.
NODES_LIMIT_S = 10.0
# How many of the slowest such tests the summary names.
NAMED_SLOWEST = 5


# About what a test of each tier takes here [s], for a test that has not run here before.
TIER_COST_S = {'quick': 0.3, 'nodes': 3.0, 'slow': 10.0}
# Where pytest's cache keeps each test's time [s] (setup, call and teardown) in its last run,
# by node id.
SECONDS_KEY = 'multileg/test_seconds'


def tiers_of(item):
    """The tier markers ``item`` carries (module, class and its own), without repeats."""
    return sorted({mark.name for mark in item.iter_markers() if mark.name in TIERS})


def pytest_runtest_setup(item):
    """A test that carries no tier, or more than one, fails before it runs."""
    tiers = tiers_of(item)
    if len(tiers) != 1:
        pytest.fail(f'{item.nodeid} carries tier marker(s) {tiers or "none"}: give it exactly '
                    f'one of {", ".join(TIERS)} (see pytest.ini)', pytrace=False)


def files_longest_first(items, seconds):
    """Sort ``items`` (in place, stably) so that the files whose selected tests take longest
    come first: a test takes what it took in its last run (``seconds``, by node id), else its
    tier's :data:`TIER_COST_S`."""
    cost = collections.defaultdict(float)
    for item in items:
        tiers = tiers_of(item)
        guess = TIER_COST_S[tiers[0]] if len(tiers) == 1 else 0.0
        cost[item.path] += seconds.get(item.nodeid, guess)
    items.sort(key=lambda item: -cost[item.path])


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_auto_num_workers(config):
    """``pytest -n auto`` starts a worker per core and one more (pytest.ini caps them at 4): a
    nodes test waits for real-time runs for much of its time, so a worker fewer would leave a
    core idle then.  ``-m quick`` waits for none: a worker per core.
    ``PYTEST_XDIST_AUTO_NUM_WORKERS`` sets the number, as in pytest-xdist."""
    if os.environ.get('PYTEST_XDIST_AUTO_NUM_WORKERS'):
        return None
    cores = len(os.sched_getaffinity(0))
    return cores if config.getoption('markexpr').strip() == 'quick' else cores + 1


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config, items):
    """Under ``pytest -n``, the workers are handed whole files (pytest.ini) longest first, so
    that no long file is the last to start; in one process the order is the files' own.  Last,
    so that only the tests that ``-m`` and ``-k`` selected count."""
    if not os.environ.get('PYTEST_XDIST_WORKER'):
        return
    cache = getattr(config, 'cache', None)
    files_longest_first(items, cache.get(SECONDS_KEY, {}) if cache is not None else {})


class TierClock:
    """Sums the time of each tier's tests (setup, call and teardown) and prints one line per
    tier at the end: what each tier costs in one run of the whole suite (under ``pytest -n``,
    the sum over the workers, which the first line says).  The run that drives the tests
    (not a worker) keeps each test's time in pytest's cache, for the next run's order."""

    def __init__(self):
        self.tests = dict.fromkeys(TIERS + ('untiered',), 0)
        self.seconds = dict.fromkeys(TIERS + ('untiered',), 0.0)
        self.test_seconds = collections.defaultdict(float)
        self.nodes_tests = set()

    def pytest_runtest_logreport(self, report):
        tiers = [name for name in TIERS if name in report.keywords]
        tier = tiers[0] if len(tiers) == 1 else 'untiered'
        self.seconds[tier] += report.duration
        self.test_seconds[report.nodeid] += report.duration
        if report.when == 'setup':
            self.tests[tier] += 1
            if tier == 'nodes':
                self.nodes_tests.add(report.nodeid)

    def pytest_sessionfinish(self, session):
        cache = getattr(session.config, 'cache', None)
        if cache is None or hasattr(session.config, 'workerinput') or not self.test_seconds:
            return
        known = cache.get(SECONDS_KEY, {})
        known.update(self.test_seconds)
        cache.set(SECONDS_KEY, known)

    def pytest_terminal_summary(self, terminalreporter):
        lines = [f'tier {tier}: {count} tests, {self.seconds[tier]:.1f} s'
                 for tier, count in self.tests.items() if count]
        if not lines:
            return
        over = sorted(((self.test_seconds[nodeid], nodeid) for nodeid in self.nodes_tests
                       if self.test_seconds[nodeid] > NODES_LIMIT_S), reverse=True)
        if self.nodes_tests:
            named = ', '.join(f'{nodeid} {seconds:.1f} s'
                              for seconds, nodeid in over[:NAMED_SLOWEST])
            lines.append(f'nodes tests over {NODES_LIMIT_S:g} s: {len(over)} of '
                         f'{len(self.nodes_tests)}' + (f' (slowest: {named})' if over else ''))
        workers = len(getattr(terminalreporter.config.option, 'tx', None) or ())
        if workers > 1:
            lines.insert(0, f'{workers} workers in parallel: a tier\'s time is its tests\' '
                            'times summed')
        terminalreporter.section('time by tier')
        for line in lines:
            terminalreporter.write_line(line)
        # .ci/run prints them again at its end, for each environment.
        report = os.environ.get('MULTILEG_TIER_REPORT')
        if report:
            Path(report).write_text(''.join(line + '\n' for line in lines))


def pytest_configure(config):
    config.pluginmanager.register(TierClock(), 'tier_clock')


