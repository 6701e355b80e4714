"""Shared fixtures of the Python/ROS tests under tests/ros/.

Run these tests only through tests/ros/netns.sh (a loopback-only network namespace):

    bash tests/ros/setup_ros_env.sh && bash tests/ros/netns.sh python -m pytest -q tests/ros

Any test that creates a DDS participant must take the ``ros_context`` fixture (directly
or through ``node_factory``), which refuses to start one unless the process is inside a
network namespace whose only interface is lo.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Iterator

import pytest

REPO = Path(__file__).resolve().parents[2]


def pytest_configure(config):
    # lark-parser 0.12 (a dependency of the rosidl parser) imports sre_parse
    config.addinivalue_line("filterwarnings", "ignore:module 'sre_:DeprecationWarning")


def network_interfaces() -> set[str]:
    """The interfaces of this process's network namespace.

    /proc/net/dev is per namespace (unlike /sys/class/net, which shows the namespace
    sysfs was mounted in).
    """
    names = set()
    with open("/proc/net/dev", encoding="ascii") as f:
        for line in f.readlines()[2:]:
            names.add(line.split(":", 1)[0].strip())
    return names


def in_loopback_only_netns() -> bool:
    return network_interfaces() == {"lo"}


def require_loopback_netns() -> None:
    if not in_loopback_only_netns():
        pytest.fail(
            "refusing to start DDS outside a loopback-only network namespace "
            f"(interfaces here: {sorted(network_interfaces())}); run the tests through "
            "tests/ros/netns.sh",
            pytrace=False,
        )


@pytest.fixture
def ros_context() -> Iterator["rclpy.context.Context"]:  # noqa: F821
    """A fresh rclpy context, initialised only inside a loopback-only namespace."""
    require_loopback_netns()
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        ctx.try_shutdown()


@pytest.fixture
def node_factory(ros_context) -> Iterator[Callable[[str], "rclpy.node.Node"]]:  # noqa: F821
    """make(name) -> an rclpy Node in ``ros_context``; all are destroyed afterwards."""
    from rclpy.node import Node

    nodes: list[Node] = []

    def make(name: str) -> Node:
        node = Node(name, context=ros_context)
        nodes.append(node)
        return node

    yield make
    for node in nodes:
        node.destroy_node()


@pytest.fixture
def executor(ros_context):
    """A SingleThreadedExecutor in ``ros_context``."""
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ros_context)
    yield ex
    ex.shutdown(timeout_sec=1.0)


def spin_until(executor, done: Callable[[], bool], timeout: float, step: float = 0.05,
               every: Callable[[], None] | None = None, every_period: float = 0.2) -> bool:
    """Spin ``executor`` until ``done()`` or ``timeout`` seconds; True if done.

    ``every`` (if given) is called every ``every_period`` seconds while waiting, e.g. to
    re-publish until a late-matching subscriber has a sample.
    """
    deadline = time.monotonic() + timeout
    next_every = 0.0
    while not done():
        now = time.monotonic()
        if now >= deadline:
            return False
        if every is not None and now >= next_every:
            every()
            next_every = now + every_period
        executor.spin_once(timeout_sec=step)
    return True


@pytest.fixture(name="spin_until")
def spin_until_fixture():
    """The ``spin_until`` helper above, as a fixture."""
    return spin_until


@pytest.fixture
def start_node(tmp_path):
    """start_node(*ros_args, env=None) -> a running NodeProcess (node_harness.py); every one
    is stopped afterwards and its log printed (pytest shows it when the test fails)."""
    import signal

    from node_harness import NodeProcess

    procs = []

    def start(*ros_args: str, env: dict[str, str] | None = None):
        p = NodeProcess(list(ros_args), tmp_path / f"node{len(procs)}.log", env)
        procs.append(p)
        return p

    yield start
    for p in procs:
        if p.running():
            p.stop(signal.SIGTERM, timeout=3.0)
        print(f"----- node log ({' '.join(p.args[1:])}) -----\n{p.log()}")


@pytest.fixture
def probe(node_factory, executor, request):
    """An rclpy node spun by ``executor``, named after the test module."""
    node = node_factory(request.module.__name__.rsplit(".", 1)[-1] + "_probe")
    executor.add_node(node)
    return node
