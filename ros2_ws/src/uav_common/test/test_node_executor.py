"""uav_common.node.new_executor: a SIGINT that arrives while an executor is being built waits until it is whole."""

import os
import signal
import time

import pytest

from uav_common.node import new_executor


class SlowToBuild:
    """Stands in for an rclpy executor: the signal arrives half-way through its constructor."""

    built: list = []

    def __init__(self, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)  # an unheld SIGINT raises KeyboardInterrupt here, leaving the object half-built
        self.kwargs = kwargs
        SlowToBuild.built.append(self)


def test_a_signal_during_construction_is_held_until_the_executor_is_whole():
    SlowToBuild.built.clear()
    with pytest.raises(KeyboardInterrupt):
        new_executor(SlowToBuild, num_threads=2)
    assert len(SlowToBuild.built) == 1 and SlowToBuild.built[0].kwargs == {"num_threads": 2}
    assert signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, set())  # the mask is restored


def test_without_holding_the_signal_the_constructor_is_cut_short():
    SlowToBuild.built.clear()
    with pytest.raises(KeyboardInterrupt):
        SlowToBuild()
    assert SlowToBuild.built == []


def test_the_default_is_rclpys_single_threaded_executor():
    import rclpy
    import rclpy.executors

    rclpy.init()
    try:
        executor = new_executor()
        assert isinstance(executor, rclpy.executors.SingleThreadedExecutor)
        executor.shutdown()
    finally:
        rclpy.shutdown()
