"""Who owns time in a run: the one rule that sim_node, ``multileg run``, ``walk``, the demo and
the launch file follow.

sim_node publishes ``/clock`` (it owns time) in lock-step, at any real-time factor but 1, and
when asked to (``publish_clock``); the other nodes of the run (a recorder, a viewer) then
follow ``/clock`` (``use_sim_time``), as they do whenever ``use_sim_time`` is asked for.  The
driver (the gait or controller) follows it too, except in lock-step, where it answers each
tick at the tick's own time and its clock has nothing to do.  A run with a driver at
real-time factor 0 is lock-step: free running, the driver would sample its wave at whatever
simulated instants its timer happens to see, and the run's physics would depend on the
machine's speed.  sim_node on its own at 0 runs as fast as possible.
"""

from dataclasses import dataclass

__all__ = ['TimeRoles', 'time_roles']


@dataclass(frozen=True)
class TimeRoles:
    """The rule's answers for one run.

    Attributes
    ----------
    lock_step : bool
        sim_node advances only on the driver's answer to each tick.
    sim_publishes_clock : bool
        sim_node publishes ``/clock``.
    sim_follows_clock : bool
        sim_node's own ROS clock is ``/clock`` (``use_sim_time`` asked for).
    driver_follows_clock : bool
        The gait or controller runs on ``/clock``.
    others_follow_clock : bool
        A recorder and any other node of the run follow ``/clock``.
    """

    lock_step: bool
    sim_publishes_clock: bool
    sim_follows_clock: bool
    driver_follows_clock: bool
    others_follow_clock: bool


def time_roles(real_time_factor=1.0, lock_step=False, use_sim_time=False,
               publish_clock=False, driven=True):
    """The :class:`TimeRoles` of a run.

    Parameters
    ----------
    real_time_factor : float
        Simulated seconds per wall second (0: as fast as possible).
    lock_step : bool
        Lock-step asked for.
    use_sim_time : bool
        Every node on ``/clock`` asked for.
    publish_clock : bool
        sim_node to publish ``/clock`` even at real-time factor 1.
    driven : bool
        A driver (gait or controller) takes part.
    """
    lock = bool(lock_step) or (driven and real_time_factor == 0.0)
    publishes = lock or bool(publish_clock) or real_time_factor != 1.0
    asked = bool(use_sim_time)
    return TimeRoles(lock, publishes, asked, (publishes and not lock) or asked,
                     publishes or asked)
