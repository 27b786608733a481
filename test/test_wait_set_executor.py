"""The nodes' executor (multileg_ros.ros.wait_set_executor) serves every kind of entity rclpy
attaches to a node, in this process, on this distribution: timers, subscriptions (messages
and serialized), services and clients (the parameter services too), guard conditions,
coroutine callbacks and tasks; it picks up entities made or destroyed between turns and
leaves out a callback group that refuses its entities."""

import time

import pytest
from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from std_msgs.msg import String
from std_srvs.srv import Trigger

from multileg_ros.ros.node_main import PolledCallbackGroup
from multileg_ros.ros import wait_set_executor
from multileg_ros.ros.wait_set_executor import WaitSetExecutor

pytestmark = pytest.mark.nodes


def spin_until(executor, condition, timeout=20.0):
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, 'timed out'
        executor.spin_once(timeout_sec=0.05)


@pytest.fixture
def nodes(ros_context):
    talker = Node('talker', context=ros_context)
    listener = Node('listener', context=ros_context)
    executor = WaitSetExecutor(context=ros_context)
    executor.add_node(talker)
    executor.add_node(listener)
    yield talker, listener, executor
    executor.shutdown()
    talker.destroy_node()
    listener.destroy_node()


def test_timers_subscriptions_and_serialized_messages(nodes):
    talker, listener, executor = nodes
    heard, raw = [], []
    listener.create_subscription(String, 'chat', heard.append, 100)
    listener.create_subscription(String, 'chat', raw.append, 100, raw=True)
    publisher = talker.create_publisher(String, 'chat', 100)
    ticks = []
    talker.create_timer(0.01, lambda: ticks.append(time.monotonic()))
    spin_until(executor, lambda: len(ticks) >= 5)
    spin_until(executor, lambda: publisher.get_subscription_count() == 2)
    for k in range(20):
        publisher.publish(String(data=f'm{k}'))
    spin_until(executor, lambda: len(heard) == 20 and len(raw) == 20)
    assert [m.data for m in heard] == [f'm{k}' for k in range(20)]
    assert [deserialize_message(r, String).data for r in raw] == [m.data for m in heard]


def test_services_clients_and_the_parameter_services(nodes):
    talker, listener, executor = nodes

    def answer(request, response):
        response.success, response.message = True, 'answered'
        return response
    talker.create_service(Trigger, 'ask', answer)
    client = listener.create_client(Trigger, 'ask')
    spin_until(executor, client.service_is_ready)
    future = client.call_async(Trigger.Request())
    spin_until(executor, future.done)
    assert future.result().message == 'answered'
    talker.declare_parameter('gain', 1.0)
    from rcl_interfaces.srv import SetParameters
    setter = listener.create_client(SetParameters, '/talker/set_parameters')
    spin_until(executor, setter.service_is_ready)
    future = setter.call_async(SetParameters.Request(
        parameters=[Parameter('gain', value=2.5).to_parameter_msg()]))
    spin_until(executor, future.done)
    assert future.result().results[0].successful
    assert talker.get_parameter('gain').value == 2.5


def test_guard_conditions_coroutines_and_tasks(nodes):
    talker, listener, executor = nodes
    guarded = []
    guard = talker.create_guard_condition(lambda: guarded.append(True))
    guard.trigger()
    spin_until(executor, lambda: guarded)
    # A coroutine callback that awaits a future resumes in a later turn.
    from rclpy.task import Future
    waiting, resumed = Future(executor=executor), []

    async def on_message(msg):
        resumed.append(await waiting)
    listener.create_subscription(String, 'later', on_message, 10)
    publisher = talker.create_publisher(String, 'later', 10)
    spin_until(executor, lambda: publisher.get_subscription_count() == 1)
    publisher.publish(String(data='x'))
    executor.spin_once(timeout_sec=0.5)
    assert not resumed
    waiting.set_result('done')
    spin_until(executor, lambda: resumed == ['done'])

    async def task():
        return 42
    created = executor.create_task(task)
    spin_until(executor, created.done)
    assert created.result() == 42


def test_entities_made_and_destroyed_between_turns_and_a_refusing_group(nodes):
    talker, listener, executor = nodes
    publisher = talker.create_publisher(String, 'topic', 10)
    first, polled = [], []
    subscription = listener.create_subscription(String, 'topic', first.append, 10)
    listener.create_subscription(String, 'topic', polled.append, 10,
                                 callback_group=PolledCallbackGroup())
    spin_until(executor, lambda: publisher.get_subscription_count() == 2)
    publisher.publish(String(data='a'))
    spin_until(executor, lambda: first)
    listener.destroy_subscription(subscription)
    later = []
    listener.create_subscription(String, 'topic', later.append, 10)
    spin_until(executor, lambda: publisher.get_subscription_count() == 2)
    publisher.publish(String(data='b'))
    spin_until(executor, lambda: later)
    assert [m.data for m in first] == ['a'] and [m.data for m in later] == ['b']
    assert not polled  # taken by its node itself, never by the executor
    assert issubclass(PolledCallbackGroup, CallbackGroup)


def test_a_message_of_this_process_is_served_without_a_wait_and_the_rest_still_are(nodes):
    talker, listener, executor = nodes
    waits = []
    entities_wait = wait_set_executor._Entities.wait

    def counted_wait(entities, timeout_ns, everything=True):
        waits.append(everything)
        return entities_wait(entities, timeout_ns, everything)
    heard = []
    plain = listener.create_subscription(String, 'relay', lambda msg: heard.append(msg.data),
                                         10)
    publisher = talker.create_publisher(String, 'relay', 10)
    spin_until(executor, lambda: publisher.get_subscription_count() == 1)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(wait_set_executor._Entities, 'wait', counted_wait)
        # The message is in the reader once published: the next turn serves it, no wait.
        executor.spin_once(timeout_sec=0.0)
        waits.clear()
        publisher.publish(String(data='first'))
        executor.spin_once(timeout_sec=5.0)
        assert heard == ['first'] and waits == []

        # A subscription fed on every turn (its callback publishes the next message) does
        # not keep the timers and services from being served.
        def relay(msg):
            heard.append(msg.data)
            publisher.publish(String(data=str(len(heard))))
        listener.destroy_subscription(plain)
        relaying = listener.create_subscription(String, 'relay', relay, 10)
        spin_until(executor, lambda: publisher.get_subscription_count() == 1)
        ticks = []
        talker.create_timer(0.01, lambda: ticks.append(True))
        talker.create_service(Trigger, 'ask', lambda request, response: response)
        client = listener.create_client(Trigger, 'ask')
        spin_until(executor, client.service_is_ready)
        heard.clear()
        publisher.publish(String(data='0'))
        future = client.call_async(Trigger.Request())
        # Until a wait on the messages alone has come too (the turns a full wait leaves them
        # are counted in wall time, which a busy machine stretches).
        spin_until(executor, lambda: future.done() and len(ticks) >= 3 and False in waits)
        assert len(heard) > 3 * wait_set_executor.TAKE_TURNS  # the relay ran all along
        turns = len(heard)
        assert len(waits) >= turns // (wait_set_executor.TAKE_TURNS + 1)
        # The service was answered by a wait on every entity; the waits between, on the
        # timers, subscriptions and guard conditions alone.
        assert True in waits and False in waits

        # No message comes: every turn waits on every entity, a request the moment it comes.
        listener.destroy_subscription(relaying)
        spin_until(executor, lambda: publisher.get_subscription_count() == 0)
        ticked = len(ticks)
        spin_until(executor, lambda: len(ticks) > ticked)
        waits.clear()
        for _ in range(3):
            future = client.call_async(Trigger.Request())
            spin_until(executor, future.done)
        assert waits and all(waits)
