"""A bound on the middleware's part of a node's exit.

Once a node's own work is done (its outputs closed), what is left of its exit belongs to the
middleware: deleting the DDS participant.  With rmw_fastrtps that deletion can busy-wait for
many seconds: ``DomainParticipant::set_listener(nullptr)`` spins until a discovery callback in
flight (a peer leaving at the same moment) has ended, while that callback's thread waits for
a mutex inside Fast DDS's listener (the stacks of one process in 250 lock-step rounds stopped
together with their peer, Jazzy, Fast DDS 2.14; eProsima/Fast-DDS#6513).
The wait runs inside an rclpy call that holds the GIL, so no Python thread or signal handler
can run meanwhile.  :func:`arm_exit_deadline` therefore sets a POSIX timer whose expiry runs
libc's ``puts`` (the message) and ``_exit`` (the run's exit status) on threads of their own,
without Python.  Linux only; elsewhere it does nothing.
"""

import ctypes
import ctypes.util
import sys

__all__ = ['arm_exit_deadline']

_CLOCK_MONOTONIC = 1
_SIGEV_THREAD = 2
_IONBF = 2
# Between the message and the exit [s], for the message's thread to write it.
_MESSAGE_LEAD = 0.05


class _Sigevent(ctypes.Structure):
    """``struct sigevent`` (64 bytes) with the ``SIGEV_THREAD`` members of its union."""

    _fields_ = [('value', ctypes.c_void_p), ('signo', ctypes.c_int), ('notify', ctypes.c_int),
                ('function', ctypes.c_void_p), ('attributes', ctypes.c_void_p),
                ('padding', ctypes.c_int * 8)]


class _Timespec(ctypes.Structure):
    _fields_ = [('seconds', ctypes.c_long), ('nanoseconds', ctypes.c_long)]


class _Itimerspec(ctypes.Structure):
    _fields_ = [('interval', _Timespec), ('value', _Timespec)]


# What an armed deadline needs for as long as the process lives: the message and the timers.
_kept = []


def _libc():
    libc = ctypes.CDLL(None, use_errno=True)
    if not hasattr(libc, 'timer_create'):  # glibc before 2.34
        libc = ctypes.CDLL(ctypes.util.find_library('rt'), use_errno=True)
    return libc


def _start_timer(libc, seconds, function, value):
    event = _Sigevent(value=value, notify=_SIGEV_THREAD,
                      function=ctypes.cast(function, ctypes.c_void_p).value)
    timer = ctypes.c_void_p()
    if libc.timer_create(_CLOCK_MONOTONIC, ctypes.byref(event), ctypes.byref(timer)) != 0:
        raise OSError(ctypes.get_errno(), 'timer_create failed')
    whole = int(seconds)
    expiry = _Itimerspec(value=_Timespec(whole, int((seconds - whole) * 1e9)))
    if libc.timer_settime(timer, 0, ctypes.byref(expiry), None) != 0:
        raise OSError(ctypes.get_errno(), 'timer_settime failed')
    _kept.append(timer)


def arm_exit_deadline(seconds, status, message):
    """End the process with ``status`` ``seconds`` from now, printing ``message`` (one line,
    on standard output) just before, unless it has exited by then.

    Returns
    -------
    bool
        Whether the deadline is armed (``False`` where the platform has no POSIX timers).
    """
    if not sys.platform.startswith('linux'):
        return False
    for stream in (sys.stdout, sys.stderr):  # _exit flushes nothing
        if stream is not None:
            stream.flush()
    try:
        libc = _libc()
        # C's own stdout buffer (Python's sys.stdout is another): unbuffered, so the line is
        # written before _exit, which flushes nothing.
        libc.setvbuf(ctypes.c_void_p.in_dll(libc, 'stdout'), None, _IONBF, 0)
        text = ctypes.create_string_buffer(message.encode())
        _kept.append(text)
        _start_timer(libc, seconds, libc.puts, ctypes.addressof(text))
        _start_timer(libc, seconds + _MESSAGE_LEAD, libc._exit, status)
    except (OSError, AttributeError, ValueError):
        return False
    return True
