"""Starting and stopping the Rust node (biped_dynamics_node) from the pytest suite, and
small rclpy helpers shared by tests/ros/test_node.py.

The node runs as a child process of pytest, which itself runs inside tests/ros/netns.sh's
loopback-only network namespace; every child inherits it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from conftest import REPO, require_loopback_netns

DEFAULT_NAME = "biped_dynamics_node"


def node_binary() -> Path:
    """target/release/biped_dynamics_node, or $BIPED_NODE_BIN."""
    path = Path(os.environ.get("BIPED_NODE_BIN") or REPO / "target" / "release" / "biped_dynamics_node")
    if not path.is_file() or not os.access(path, os.X_OK):
        import pytest

        pytest.fail(f"node binary {path} not found: build it with "
                    "`cargo build --release --bin biped_dynamics_node` (or set BIPED_NODE_BIN)",
                    pytrace=False)
    return path


class NodeProcess:
    """One running biped_dynamics_node; stderr goes to a file the test can read."""

    def __init__(self, ros_args: list[str], log_path: Path, env: dict[str, str] | None = None):
        require_loopback_netns()
        self.args = [str(node_binary()), "--ros-args", *ros_args] if ros_args else [str(node_binary())]
        self.log_path = log_path
        # same ROS_DOMAIN_ID as this process's rclpy contexts, unless `env` says otherwise
        full_env = dict(os.environ)
        full_env.update(env or {})
        self._log = open(log_path, "w", encoding="utf-8")
        self.proc = subprocess.Popen(self.args, stdout=self._log, stderr=subprocess.STDOUT, env=full_env)
        self.returncode: int | None = None

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(encoding="utf-8", errors="replace")

    def running(self) -> bool:
        return self.proc.poll() is None

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 5.0) -> tuple[int, float]:
        """Sends `sig`; returns (exit code, seconds until exit). Kills after `timeout`."""
        if self.proc.poll() is not None:
            self.returncode = self.proc.returncode
            return self.returncode, 0.0
        t0 = time.monotonic()
        self.proc.send_signal(sig)
        try:
            self.returncode = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.returncode = self.proc.wait()
            return self.returncode, float("inf")
        finally:
            self._log.close()
        return self.returncode, time.monotonic() - t0

    def wait_exit(self, timeout: float = 10.0) -> int:
        self.returncode = self.proc.wait(timeout)
        self._log.close()
        return self.returncode


def run_node_to_exit(ros_args: list[str], timeout: float = 10.0, env: dict[str, str] | None = None):
    """Runs the node expecting it to exit by itself (bad startup); (code, output)."""
    require_loopback_netns()
    full_env = dict(os.environ)
    full_env.update(env or {})
    args = [str(node_binary()), *ros_args]
    done = subprocess.run(args, capture_output=True, text=True, timeout=timeout, env=full_env)
    return done.returncode, done.stdout + done.stderr


class Inbox:
    """Collects messages of several subscriptions: inbox[topic] is a list."""

    def __init__(self):
        self.messages: dict[str, list[Any]] = {}

    def callback(self, topic: str) -> Callable[[Any], None]:
        self.messages.setdefault(topic, [])
        return lambda msg: self.messages[topic].append(msg)

    def __getitem__(self, topic: str) -> list[Any]:
        return self.messages.setdefault(topic, [])

    def with_stamp(self, topic: str, stamp: tuple[int, int]) -> list[Any]:
        return [m for m in self[topic] if stamp_of(m) == stamp]


def stamp_of(msg) -> tuple[int, int]:
    if hasattr(msg, "header"):
        return msg.header.stamp.sec, msg.header.stamp.nanosec
    return msg.transforms[0].header.stamp.sec, msg.transforms[0].header.stamp.nanosec


def xyz(v) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


def xyzw(q) -> np.ndarray:
    return np.array([q.x, q.y, q.z, q.w])
