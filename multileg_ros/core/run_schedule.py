"""The schedule of a run as sim_node drives it: when to publish, to ask, to stop, and how far
to step.

Pure core: a :class:`RunSchedule` holds one
:class:`~multileg_ros.core.stepped_body.ChainSimulator`
and knows every instant of the run in steps: publish and marker instants, the end of the
duration, the tenths of progress, the step at which a held command times out, and in lock-step
the step that waits for the next command.  It advances the body to the next such instant in
one compiled call and says, as a :class:`Due`, which events fell due there; the node turns
events into messages and log lines.  Against the wall clock it paces a real-time factor, runs
slices as fast as possible, and re-asks a lost lock-step command.
"""

import enum
import math
import time

__all__ = ['Event', 'Due', 'RunSchedule', 'steps_per', 'timeout_steps', 'rate_problem']

# Behind the wall clock by up to this much [s], the run makes up the steps it missed in one
# burst; further behind, it paces on from where it is and reports that it cannot keep the
# real-time factor.
MAX_CATCH_UP_WALL = 1.0
# Lock-step: wall seconds without the awaited command before it is asked for again.
LOCK_STEP_RETRY_WALL = 1.0


class Event(enum.Flag):
    """What falls due at one step of a run."""

    NONE = 0
    #: Before stepping on: no command for ``command_timeout`` simulated seconds, the forces
    #: were set to zero.
    FORCES_TIMED_OUT = enum.auto()
    #: Lock-step: the steps of a command are done, the next command is due (ask for it).
    COMMAND_DUE = enum.auto()
    #: A publish instant, or the end of the duration.
    STATE = enum.auto()
    #: A publish instant that is also a marker instant.
    MARKERS = enum.auto()
    #: Another tenth of the duration is done.
    PROGRESS = enum.auto()
    #: The duration is reached (in lock-step the run still waits for its final command).
    END = enum.auto()
    #: The run is over.
    FINISHED = enum.auto()
    #: The next state would not have been finite; the last finite one is kept.
    FAILED = enum.auto()
    #: Pacing: further behind the wall clock than the catch-up allows; it skipped ahead.
    FELL_BEHIND = enum.auto()
    #: A command came after the held one had timed out.
    RESUMED = enum.auto()


class Due:
    """Events that fell due at step ``step_index`` (``steps_behind``: with ``FELL_BEHIND``).

    ``event in due`` tests one event.  The events are kept as their integer bits, so that the
    test is one ``&`` of two integers (a node makes several per state).
    """

    __slots__ = ('step_index', 'bits', 'steps_behind')

    def __init__(self, step_index, events, steps_behind=0):
        self.step_index = step_index
        self.bits = events if isinstance(events, int) else events._value_
        self.steps_behind = steps_behind

    @property
    def events(self):
        return Event(self.bits)

    def __contains__(self, event):
        return self.bits & event._value_ != 0

    def __eq__(self, other):
        return (isinstance(other, Due) and (self.step_index, self.bits, self.steps_behind)
                == (other.step_index, other.bits, other.steps_behind))

    def __repr__(self):
        return (f'Due(step_index={self.step_index}, events={self.events!r}, '
                f'steps_behind={self.steps_behind})')


# The events that the stepping itself finds due, as plain integer bits.
_COMMAND_DUE, _STATE, _MARKERS, _PROGRESS, _END, _FINISHED = (
    event._value_ for event in (Event.COMMAND_DUE, Event.STATE, Event.MARKERS, Event.PROGRESS,
                                Event.END, Event.FINISHED))


def steps_per(rate, step):
    """The whole number of steps of ``step`` [s] in one period of ``rate`` [1/s], or ``None``
    when the period is no whole number of steps."""
    steps = 1.0 / (rate * step)
    return int(round(steps)) if abs(steps - round(steps)) < 1e-6 and round(steps) >= 1 else None


def timeout_steps(timeout, step):
    """The fewest steps of ``step`` [s] that last longer than ``timeout`` [s], at least one;
    ``None`` for an infinite ``timeout``."""
    if not math.isfinite(timeout):
        return None
    steps = int(timeout / step)
    while steps * step <= timeout:
        steps += 1
    while steps > 1 and (steps - 1) * step > timeout:
        steps -= 1
    return steps


def rate_problem(step, publish_rate, marker_rate=0.0, step_name='the step'):
    """Why ``publish_rate`` or ``marker_rate`` [1/s] (0: no markers) does not fit a step of
    ``step`` [s] (its period is no whole number of steps), or ``None``; the reason calls the
    step ``step_name``."""
    for name, rate in (('publish_rate', publish_rate), ('marker_rate', marker_rate)):
        if (rate > 0.0 or name == 'publish_rate') and steps_per(rate, step) is None:
            return (f'{name} {rate:g} Hz does not divide the step rate {1.0 / step:g} Hz of '
                    f'{step_name} {step:g} s')
    return None


class RunSchedule:
    """The instants of one run, and the stepping between them.

    Parameters
    ----------
    simulator : multileg_ros.core.stepped_body.ChainSimulator
        The body; the schedule steps it and holds its commands.
    publish_rate : float
        States per simulated second; its period must be a whole number of steps.
    marker_rate : float
        Marker messages per simulated second (0: none); markers go out at the publish
        instants that are also marker instants.
    duration : float
        Simulated seconds of the run (0: forever).
    command_timeout : float
        Simulated seconds a command is held before the forces fall back to zero.
    real_time_factor : float
        Simulated seconds per wall second for :meth:`paced`.
    lock_step : bool
        Step ``steps_per_command`` steps per command (:meth:`command_steps`) and ask for the
        next one when they are done.
    steps_per_command : int
    clock : callable
        Wall clock in seconds, monotonic (:func:`time.monotonic`).
    """

    def __init__(self, simulator, publish_rate, marker_rate=0.0, duration=0.0,
                 command_timeout=math.inf, real_time_factor=0.0, lock_step=False,
                 steps_per_command=1, clock=time.monotonic):
        self.sim = simulator
        step = simulator.step_size
        problem = rate_problem(step, publish_rate, marker_rate)
        if problem:
            raise ValueError(problem)
        self.publish_every = steps_per(publish_rate, step)
        self.marker_every = steps_per(marker_rate, step) if marker_rate > 0.0 else None
        self.duration_steps = math.ceil(duration / step - 1e-9) if duration > 0.0 else None
        self._command_timeout = command_timeout
        self._timeout_steps = timeout_steps(command_timeout, step)
        self.real_time_factor = real_time_factor
        self.lock_step = lock_step
        self.steps_per_command = steps_per_command
        self.clock = clock
        self.started = False
        self.paused = False
        self.asked_again = 0
        # Paused: the steps still to take on request (step_paused), else 0.
        self.step_budget = 0
        self._clear_run()

    def _clear_run(self):
        self.finished = False
        self.final_command_pending = False
        self.last_command_step = None
        self.command_timed_out = False
        self.timeout_step = None
        self.awaited_step = None
        # Lock-step: the step at which the held command's steps are done.
        self.command_end_step = None
        self.next_progress = 1
        self.anchor()

    # -- state of the run --------------------------------------------------------------------
    @property
    def command_timeout(self):
        """Simulated seconds a command is held before the forces fall back to zero."""
        return self._command_timeout

    @command_timeout.setter
    def command_timeout(self, seconds):
        self._command_timeout = seconds
        self._timeout_steps = timeout_steps(seconds, self.sim.step_size)
        self.timeout_step = self._timeout_step()

    @property
    def running(self):
        """Started, neither paused (unless it has steps to take on request) nor finished, and
        the state finite."""
        return (self.started and (not self.paused or self.step_budget > 0)
                and not self.finished and not self.sim.failed)

    def anchor(self):
        """Tie the current simulated time to now on the wall clock."""
        self.anchor_wall = self.clock()
        self.anchor_step = self.sim.step_index

    def start(self):
        """The run begins now."""
        self.started = True
        self.anchor()

    def reset(self, initial_angle=None, perturbation=None, seed=None, time=True, state=True):
        """Back to the initial state at time 0 with zero forces, the run begun again (arguments
        as :meth:`~multileg_ros.core.stepped_body.ChainSimulator.reset`); ``state`` ``False``
        keeps the body's state, ``time`` ``False`` the time and the run's course."""
        self.sim.reset(initial_angle, perturbation, seed, time=time, state=state)
        self.sim.zero_forces()
        if time:
            self._clear_run()
        self.step_budget = 0

    def pause(self, paused):
        """Hold the run (``paused``) or let it go on; a run let go after a pause goes on from
        now on the wall clock, one that runs already keeps its pace."""
        resumed = self.paused and not paused
        self.paused = bool(paused)
        self.step_budget = 0
        if resumed:
            self.anchor()

    def step_paused(self, n_steps):
        """Paused: take ``n_steps`` steps on request.  Outside lock-step they are yielded at
        once (as :meth:`steps`); in lock-step the held command's remaining steps are, and the
        rest follow the commands as they come (:meth:`command_steps`), until
        ``step_budget`` is 0."""
        if not self.paused:
            raise ValueError('steps are taken on request only while paused')
        self.step_budget = int(n_steps)
        if self.lock_step:
            yield from self.command_steps()
        else:
            yield from self.steps(self.step_budget)

    def ask_for_command(self, again=False):
        """Lock-step: whether the command for the current step is to be asked for (once per
        step unless ``again``)."""
        if again or self.awaited_step != self.sim.step_index:
            self.awaited_step = self.sim.step_index
            return True
        return False

    def take_command(self, forces):
        """Hold ``forces`` from the current step on: a float array of one force per link,
        checked (:func:`~multileg_ros.core.stepped_body.validate_forces`, as the node's
        conversion of a command gives it).

        Returns
        -------
        Event
            ``FINISHED`` when this was the final command of a lock-step run, ``RESUMED`` when
            the held command had timed out, else ``NONE``.
        """
        self.sim.hold_forces(forces)
        self.last_command_step = self.sim.step_index
        self.command_end_step = self.sim.step_index + self.steps_per_command
        resumed = self.command_timed_out
        self.command_timed_out = False
        self.timeout_step = self._timeout_step()
        if self.final_command_pending:
            self._finish()
            return Event.FINISHED
        return Event.RESUMED if resumed else Event.NONE

    def _finish(self):
        self.finished = True
        self.final_command_pending = False

    # -- stepping ----------------------------------------------------------------------------
    def steps(self, n_steps):
        """Advance up to ``n_steps`` steps, yielding a :class:`Due` at each step where
        something fell due; the body is stepped from one such step to the next in one
        compiled call.

        A ``FORCES_TIMED_OUT`` is yielded before the step it applies to, every other event
        after the step that reached it.  Stepping stops at ``FAILED`` and at ``END``.
        """
        sim = self.sim
        if self.paused:
            n_steps = min(n_steps, self.step_budget)
            self.step_budget -= n_steps
        target = sim.step_index + n_steps
        while (sim.step_index < target and not self.finished and not self.final_command_pending
               and not sim.failed):
            if self._forces_time_out():
                yield Due(sim.step_index, Event.FORCES_TIMED_OUT)
            stop = min(target, self._next_instant())
            if not sim.advance(stop - sim.step_index):
                yield Due(sim.step_index, Event.FAILED)
                return
            bits = self._events_reached()
            if bits:
                yield Due(sim.step_index, bits)

    def command_steps(self):
        """Lock-step: the held command's steps still to take, from the current step (nothing
        unless :attr:`running`; paused, at most ``step_budget`` of them)."""
        if self.running and self.command_end_step is not None:
            yield from self.steps(self.command_end_step - self.sim.step_index)
            self.anchor_wall = self.clock()

    def paced(self):
        """Step to where the wall clock says the run should be at its real-time factor."""
        if self.paused:
            return
        sim = self.sim
        elapsed = self.clock() - self.anchor_wall
        target = self.anchor_step + int(elapsed * self.real_time_factor / sim.step_size + 1e-9)
        behind = target - sim.step_index
        limit = max(self.publish_every, int(MAX_CATCH_UP_WALL * self.real_time_factor
                                            / sim.step_size))
        if behind > limit:
            yield Due(sim.step_index, Event.FELL_BEHIND, steps_behind=behind)
            self.anchor_wall = self.clock()
            self.anchor_step = sim.step_index + limit
            behind = limit
        yield from self.steps(behind)

    def fast(self, slice_wall):
        """As fast as possible for ``slice_wall`` wall seconds, a publish interval at a time."""
        slice_end = self.clock() + slice_wall
        while not self.paused and not self.finished and not self.sim.failed:
            yield from self.steps(self.publish_every)
            if self.clock() >= slice_end:
                break

    def retry(self):
        """Lock-step, called now and then: ``COMMAND_DUE`` when the awaited command is to be
        asked for again, ``FINISHED`` when the final command did not come, else ``NONE``."""
        if self.clock() - self.anchor_wall <= LOCK_STEP_RETRY_WALL:
            return Event.NONE
        if self.final_command_pending:
            self._finish()
            return Event.FINISHED
        if self.running:
            self.asked_again += 1
            self.ask_for_command(again=True)
            return Event.COMMAND_DUE
        return Event.NONE

    # -- instants ----------------------------------------------------------------------------
    def _timeout_step(self):
        """The first step index whose step runs without a fresh command for longer than
        ``command_timeout``, or ``None`` (kept in :attr:`timeout_step` when a command is
        taken, times out or the timeout changes)."""
        if (self.last_command_step is None or self.command_timed_out
                or self._timeout_steps is None):
            return None
        return self.last_command_step + self._timeout_steps

    def _forces_time_out(self):
        if self.timeout_step is None or self.sim.step_index < self.timeout_step:
            return False
        self.sim.zero_forces()
        self.command_timed_out = True
        self.timeout_step = None
        return True

    def _next_instant(self):
        """The next step index after the current one at which something falls due."""
        index = self.sim.step_index
        instant = index + self.publish_every - index % self.publish_every
        if self.duration_steps is not None:
            instant = min(instant, max(index + 1, self.duration_steps),
                          max(index + 1, -(-self.next_progress * self.duration_steps // 10)))
        if self.timeout_step is not None:
            instant = min(instant, max(index + 1, self.timeout_step))
        return instant

    def _events_reached(self):
        """The bits of the events that fall due at the current step (0: none)."""
        index = self.sim.step_index
        bits = 0
        reached_end = self.duration_steps is not None and index >= self.duration_steps
        if (self.lock_step and (index == self.command_end_step or reached_end)
                and self.ask_for_command()):
            bits |= _COMMAND_DUE
        if index % self.publish_every == 0 or reached_end:
            bits |= _STATE
            if self.marker_every and index % self.marker_every == 0:
                bits |= _MARKERS
        if self.duration_steps is not None:
            if 10 * index >= self.next_progress * self.duration_steps:
                bits |= _PROGRESS
                self.next_progress += 1
            if reached_end:
                bits |= _END
                if self.lock_step:
                    # Stay for the command of the final time, so that the applied forces
                    # cover every published state.
                    self.final_command_pending = True
                else:
                    self._finish()
                    bits |= _FINISHED
        return bits
