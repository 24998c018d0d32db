"""The executors a node process spins on (debris_core.ros.runner) and the work trigger every
node's work step runs through (debris_core.ros.trigger), on each executor.

A trigger asks for one run of the work in the node's executor, after the callback that
triggered it: any number of triggers before the run give one run, a trigger from inside the
work gives one more run after it. The same on rclpy's SingleThreadedExecutor (a guard
condition) and its EventsExecutor (a task: it refuses guard conditions).
"""
import pytest
import rclpy
from std_msgs.msg import Empty

from debris_core.config import ConfigError
from debris_core.ros.runner import (EVENTS, events_executor_available, executor_choice,
                                    EXECUTORS, make_executor, SINGLE_THREADED)
from debris_core.ros.trigger import WorkTrigger
from debris_testing.fixtures import wait_for


class Worker:
    """A node whose subscription triggers its work ``burst`` times per message."""

    def __init__(self, burst: int, again: int = 0) -> None:
        self.node = rclpy.create_node('worker')
        self.work = WorkTrigger(self.node, self._work)
        self.runs = 0
        self.received = 0
        self.burst = burst
        self.again = again  # runs that trigger once more from inside the work
        self.node.create_subscription(Empty, '/poke', self._on_poke, 10)

    def _on_poke(self, _msg: Empty) -> None:
        self.received += 1
        for _ in range(self.burst):
            self.work.trigger()

    def _work(self) -> None:
        self.runs += 1
        if self.again > 0:
            self.again -= 1
            self.work.trigger()


@pytest.mark.parametrize('executor', EXECUTORS)
def test_a_burst_of_triggers_runs_the_work_once_after_the_callback(executor):
    worker = Worker(burst=3)
    poker = rclpy.create_node('poker')
    pub = poker.create_publisher(Empty, '/poke', 10)
    ex = make_executor(executor)
    ex.add_node(worker.node)
    ex.add_node(poker)
    step = lambda: ex.spin_once(timeout_sec=0.05)  # noqa: E731
    wait_for(lambda: pub.get_subscription_count() == 1, 'the subscription', step=step)
    pub.publish(Empty())
    wait_for(lambda: worker.runs == 1, 'the first run', step=step)
    for _ in range(10):  # nothing else is pending: no second run appears
        ex.spin_once(timeout_sec=0.02)
    assert worker.runs == 1 and worker.received == 1
    worker.again = 2  # the next run triggers twice more from inside the work, one at a time
    pub.publish(Empty())
    wait_for(lambda: worker.runs == 4, 'the runs triggered from the work', step=step)
    for _ in range(10):
        ex.spin_once(timeout_sec=0.02)
    assert worker.runs == 4 and worker.received == 2
    ex.shutdown()
    worker.node.destroy_node()
    poker.destroy_node()


def test_a_trigger_before_the_node_is_spun_runs_when_it_is():
    worker = Worker(burst=1)
    worker.work.trigger()  # no executor yet: a guard condition, picked up at the first wait
    ex = make_executor(SINGLE_THREADED)
    ex.add_node(worker.node)
    wait_for(lambda: worker.runs == 1, 'the run', step=lambda: ex.spin_once(timeout_sec=0.05))
    ex.shutdown()
    worker.node.destroy_node()


@pytest.mark.parametrize('argv, supported, expected', [
    (['node', '--ros-args', '-p', 'a:=1'], EXECUTORS, EVENTS),
    (['node', '--executor', 'single_threaded', '--ros-args'], EXECUTORS, SINGLE_THREADED),
    (['node', '--executor=events'], EXECUTORS, EVENTS),
    (['node'], (SINGLE_THREADED,), SINGLE_THREADED),
    # after --ros-args the option is a ROS argument's value, not the executable's
    (['node', '--ros-args', '--executor', 'single_threaded'], EXECUTORS, EVENTS),
    (['node', '--ros-args', '-p', 'a:=1', '--', '--executor', 'single_threaded'], EXECUTORS,
     SINGLE_THREADED),
])
def test_the_executor_option_and_the_default(argv, supported, expected):
    assert events_executor_available()  # this rclpy has it (7.1.5): the default is events
    assert executor_choice(argv, supported) == expected


@pytest.mark.parametrize('argv, supported, words', [
    (['node', '--executor', 'multi_threaded'], EXECUTORS, "got 'multi_threaded'"),
    (['node', '--executor', 'events'], (SINGLE_THREADED,), 'single_threaded here'),
    (['node', '--executor'], EXECUTORS, 'needs a value'),
])
def test_a_bad_executor_option_is_a_config_error(argv, supported, words):
    with pytest.raises(ConfigError, match='--executor') as err:
        executor_choice(argv, supported)
    assert words in str(err.value)
