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


# About what a test of each tier takes here [s]: under ``pytest -n`` the files are handed to
# the workers (a whole file each, pytest.ini) in the order of their summed costs, longest first.
TIER_COST_S = {'quick': 0.3, 'nodes': 3.0, 'slow': 10.0}


def tiers_of(item):
    """The tier markers ``item`` carries (module, class and its own), without repeats."""
    return sorted({mark.name for mark in item.iter_markers() if mark.name in TIERS})


def pytest_runtest_setup(item):
    """A test that carries no tier, or more than one, fails before it runs."""
    tiers = tiers_of(item)
    if len(tiers) != 1:
        pytest.fail(f'{item.nodeid} carries tier marker(s) {tiers or "none"}: give it exactly '
                    f'one of {", ".join(TIERS)} (see pytest.ini)', pytrace=False)


def pytest_collection_modifyitems(items):
    """Under ``pytest -n``, the files whose tests should take longest come first, so that no
    long file is the last to start; in one process the order is the files' own."""
    if not os.environ.get('PYTEST_XDIST_WORKER'):
        return
    cost = collections.defaultdict(float)
    for item in items:
        tiers = tiers_of(item)
        cost[item.path] += TIER_COST_S[tiers[0]] if len(tiers) == 1 else 0.0
    items.sort(key=lambda item: -cost[item.path])


class TierClock:
    """Sums the time of each tier's tests (setup, call and teardown) and prints one line per
    tier at the end: what each tier costs in one run of the whole suite (under ``pytest -n``,
    the sum over the workers, which the first line says)."""

    def __init__(self):
        self.tests = dict.fromkeys(TIERS + ('untiered',), 0)
        self.seconds = dict.fromkeys(TIERS + ('untiered',), 0.0)
        self.nodes_tests = collections.defaultdict(float)

    def pytest_runtest_logreport(self, report):
        tiers = [name for name in TIERS if name in report.keywords]
        tier = tiers[0] if len(tiers) == 1 else 'untiered'
        self.seconds[tier] += report.duration
        if tier == 'nodes':
            self.nodes_tests[report.nodeid] += report.duration
        if report.when == 'setup':
            self.tests[tier] += 1

    def pytest_terminal_summary(self, terminalreporter):
        lines = [f'tier {tier}: {count} tests, {self.seconds[tier]:.1f} s'
                 for tier, count in self.tests.items() if count]
        if not lines:
            return
        over = sorted(((seconds, nodeid) for nodeid, seconds in self.nodes_tests.items()
                       if seconds > NODES_LIMIT_S), reverse=True)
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


