"""Leg-force patterns: constant, direct wave and retrograde wave.

All three are one travelling wave ``f_i(t) = a sin(2 pi t / T + i * lag) + b`` (link i = 1 is
the head): the constant gait has ``a = 0``, the direct wave a positive lag (the swing wave runs
from tail to head) and the retrograde wave a negative one (head to tail).
"""

from dataclasses import dataclass
import math

import numpy as np

from multileg_ros.core.defaults import DEFAULTS
from multileg_ros.core.model import finite_float

__all__ = ['GAIT_NAMES', 'MAX_FORCE', 'WaveGait', 'make_gait', 'sampled_forces', 'signed_lag',
           'wave_array']

GAIT_NAMES = ('constant', 'direct', 'retrograde')

PAPER_AMPLITUDE = 1.1
PAPER_OFFSET = 1.1
PAPER_PERIOD = 6.0
PAPER_PHASE_LAG = 2.0 * math.pi / 10.0
# The bound of gait_node's amplitude and offset: the largest force on one link that sim_node
# accepts by default (its max_force), defined once in DEFAULTS.
MAX_FORCE = DEFAULTS.max_force


def wave_array(gait_list):
    """The waves of a list of gaits as the compiled kernel takes them.

    Returns
    -------
    numpy.ndarray, shape (B, 4)
        ``[amplitude, offset, period, phase_lag]`` per gait
        (:func:`multileg_ros.core.kernel.wave_forces_into`).
    """
    return np.array([(g.amplitude, g.offset, g.period, g.phase_lag) for g in gait_list],
                    dtype=float).reshape(-1, 4)


def sampled_forces(gait_list, times, n_links, hold=0.0):
    """The forces of each gait at each of ``times``, held over ``hold`` as the integrators
    hold them, computed by the compiled kernel's wave (the one the bodies are driven by).

    Parameters
    ----------
    gait_list : sequence of WaveGait
    times : array_like, shape (S,)
    n_links : int
    hold : float
        Zero-order hold interval (:func:`multileg_ros.core.kernel.held_time`); 0: none.

    Returns
    -------
    numpy.ndarray, shape (S, B, n_links)
    """
    # Loaded here: naming a gait (a command's defaults and arguments) needs no compiler.
    from multileg_ros.core import kernel
    times = np.ascontiguousarray(times, dtype=float).reshape(-1)
    out = np.empty((times.size, len(gait_list), n_links))
    kernel.wave_samples_into(wave_array(gait_list), times, float(hold), out)
    return out


@dataclass(frozen=True)
class WaveGait:
    """A travelling wave of leg forces along the body.

    Parameters
    ----------
    amplitude : float
        Amplitude ``a`` of the sinusoid (>= 0).
    offset : float
        Mean force ``b``.
    period : float
        Period ``T`` of the forcing (> 0), dimensionless time.
    phase_lag : float
        Phase ``lag`` [rad] added per link from head to tail; > 0 is a direct wave.
    name : str
        Label used in outputs.
    """

    amplitude: float = PAPER_AMPLITUDE
    offset: float = PAPER_OFFSET
    period: float = PAPER_PERIOD
    phase_lag: float = PAPER_PHASE_LAG
    name: str = 'wave'

    def __post_init__(self):
        for field_name in ('amplitude', 'offset', 'period', 'phase_lag'):
            object.__setattr__(self, field_name,
                               finite_float(field_name, getattr(self, field_name)))
        if self.amplitude < 0.0:
            raise ValueError(f'amplitude must not be negative, got {self.amplitude}')
        if self.period <= 0.0:
            raise ValueError(f'period must be positive, got {self.period}')

    def forces(self, time, n_links):
        """Force on each link along its axis at ``time``, from the kernel's wave
        (:func:`sampled_forces`).

        Parameters
        ----------
        time : float or array_like, shape (...)
        n_links : int

        Returns
        -------
        numpy.ndarray, shape (..., n_links)
        """
        times = np.asarray(time, dtype=float)
        return sampled_forces([self], times, n_links)[:, 0].reshape(times.shape + (n_links,))

    def sampler(self, n_links):
        """:meth:`forces` of one time at a time, for a caller that asks at every step.

        Returns
        -------
        callable
            ``forces_at(time)``: the ``n_links`` forces at ``time`` [s], the values
            :meth:`forces` gives, written into one array that the next call overwrites.
        """
        from multileg_ros.core import kernel
        waves = wave_array([self])
        times = np.zeros(1)
        out = np.empty((1, 1, n_links))
        forces = out[0, 0]

        def forces_at(time):
            times[0] = time
            kernel.wave_samples_into(waves, times, 0.0, out)
            return forces
        return forces_at

    @property
    def peak_force(self):
        """The largest force on any link at any time, ``amplitude + |offset|``."""
        return self.amplitude + abs(self.offset)


def make_gait(name, amplitude=PAPER_AMPLITUDE, offset=PAPER_OFFSET, period=PAPER_PERIOD,
              phase_lag=PAPER_PHASE_LAG):
    """The paper's gait called ``name`` with the given wave parameters.

    Parameters
    ----------
    name : {'constant', 'direct', 'retrograde'}
        ``constant`` ignores ``amplitude``; ``direct`` uses ``+|phase_lag|`` and
        ``retrograde`` ``-|phase_lag|``.

    Raises
    ------
    ValueError
        For an unknown name or a bad wave parameter.
    """
    if name == 'constant':
        return WaveGait(0.0, offset, period, 0.0, name)
    return WaveGait(amplitude, offset, period, signed_lag(name, phase_lag), name)


def signed_lag(name, phase_lag):
    """The signed lag between neighbouring links [rad] of the gait called ``name`` given
    with ``phase_lag``: a magnitude that the name signs, ``+|phase_lag|`` for ``direct`` and
    ``-|phase_lag|`` for ``retrograde`` (none for ``constant``).  Inside the package a
    phase lag is always signed; this is the one place where a named gait's lag becomes one.

    Raises
    ------
    ValueError
        For an unknown name or a lag that is not a finite number.
    """
    phase_lag = finite_float('phase_lag', phase_lag)
    if name == 'constant':
        return 0.0
    if name == 'direct':
        return abs(phase_lag)
    if name == 'retrograde':
        return -abs(phase_lag)
    raise ValueError(f'unknown gait {name!r}; choose one of {", ".join(GAIT_NAMES)}')
