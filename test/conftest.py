import os
import pathlib
import sys

# Tests talk over loopback only, unless the caller chose otherwise.
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
sys.path.insert(0, str(pathlib.Path(__file__).parent))


import pytest  # noqa: E402

from helpers import fresh_domain_id, kill_leftovers, Participant  # noqa: E402

# The tiers (test/tiers.py); pytester runs that plugin on a suite of its own.
pytest_plugins = ['tiers', 'pytester']


@pytest.fixture
def domain_id():
    """A ROS_DOMAIN_ID of this test alone."""
    return fresh_domain_id()


@pytest.fixture
def participant(domain_id):
    """An rclpy node in the test process on the test's domain."""
    p = Participant(domain_id)
    yield p
    p.close()


@pytest.fixture(autouse=True)
def no_leftover_processes():
    """A node process that a failed test left running is killed, not left to load the
    machine for the tests after it."""
    yield
    kill_leftovers()


@pytest.fixture
def ros_context():
    """An initialised rclpy context of this test alone, for nodes built in the test process."""
    import rclpy
    from rclpy.context import Context
    context = Context()
    rclpy.init(context=context, domain_id=fresh_domain_id())
    yield context
    context.try_shutdown()
