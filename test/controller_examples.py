"""Controllers for the tests: one that fails on purpose, in each of the ways a run refuses."""

import math

from multileg_ros.core.controllers import Controller

FAILURES = ('raise', 'short', 'nan', 'beyond')


class Failing(Controller):
    """The constant gait's force until ``fail_at``, then a failure: ``mode`` 0 raises, 1
    returns one force too few, 2 a NaN, 3 a force beyond any max_force."""

    parameters = {'fail_at': 1.0, 'mode': 0.0}

    def command(self, t, state):
        if t < self.fail_at - 1e-9:
            return [1.1] * self.n_links
        failure = FAILURES[int(self.mode)]
        if failure == 'raise':
            raise RuntimeError('sensor lost')
        if failure == 'short':
            return [1.1] * (self.n_links - 1)
        if failure == 'nan':
            return [math.nan] * self.n_links
        return [1e6] * self.n_links
