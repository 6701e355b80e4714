"""The node's log output under hostile conditions.

- A reader of its stderr that goes away (``node 2>&1 | head``) must not stop it: the next
  log line used to panic (exit 101).
- A message quoting a huge input (a 100 kB joint name) is cut with a marker, not
  printed whole.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest

from conftest import require_loopback_netns
from node_harness import node_binary


def test_closed_stderr_does_not_stop_the_node(tmp_path):
    require_loopback_netns()
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader is gone before the first line is written
    proc = subprocess.Popen([str(node_binary()), "--ros-args", "-r", "__node:=closed_stderr"],
                            stdout=subprocess.DEVNULL, stderr=write_end)
    os.close(write_end)
    try:
        # The start-up lines are written within a second; give it three.
        time.sleep(3.0)
        assert proc.poll() is None, f"the node exited ({proc.returncode}) when its stderr reader went away"
    finally:
        proc.send_signal(signal.SIGTERM)
        code = proc.wait(timeout=10)
    assert code == 0, f"exit status after SIGTERM: {code}"


def test_huge_names_in_log_lines_are_cut(ros_context, node_factory, executor, spin_until, start_node):
    from sensor_msgs.msg import JointState

    node = start_node("-r", "__node:=long_lines")
    pub_node = node_factory("hostile_names")
    pub = pub_node.create_publisher(JointState, "joint_states", 10)
    spin_until(executor, lambda: pub.get_subscription_count() > 0, timeout=10.0)
    huge = "x" * 100_000
    msg = JointState(name=[huge], position=[0.0])
    deadline = time.monotonic() + 10.0
    while "dropped a JointState" not in node.log() and time.monotonic() < deadline:
        pub.publish(msg)
        spin_until(executor, lambda: False, timeout=0.2)
    log = node.log()
    # the name is quoted cut to a short prefix (a log line is cut at 2 KiB in any case)
    (line,) = [ln for ln in log.splitlines() if "dropped a JointState" in ln][:1]
    assert "x" * 64 + "..." in line and "x" * 65 not in line, line[:300]
    longest = max(len(line) for line in log.splitlines())
    assert longest < 4000, f"a log line of {longest} bytes"
    assert node.running()
