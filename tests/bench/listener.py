"""Holds subscriptions without reading them: the node under test sees every output heard
(it computes only what someone subscribes), and this process costs no executor time.

    listener.py --ready FILE TOPIC=pkg/msg/Type ...
    listener.py --ready FILE --all-of NAMESPACE/NODE   (every topic that node publishes)
Runs until SIGTERM/SIGINT; writes FILE once every subscription has matched a publisher.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time

import benchlib as bl


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ready", required=True)
    ap.add_argument("--match-timeout", type=float, default=30.0)
    ap.add_argument("--all-of", metavar="NAMESPACE/NODE")
    ap.add_argument("--skip", action="append", default=["/rosout", "/parameter_events"])
    ap.add_argument("subs", nargs="*", metavar="TOPIC=pkg/msg/Type")
    args = ap.parse_args()
    bl.require_netns()

    import rclpy
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    stop = bl.Stop()
    node = rclpy.create_node("bench_listener")
    qos = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
    specs = list(args.subs)
    if args.all_of:
        ns, name = args.all_of.rsplit("/", 1)
        ns = ns or "/"
        deadline = time.monotonic() + args.match_timeout
        found = []
        while not stop and not found:
            if time.monotonic() > deadline:
                print(f"listener: node {args.all_of} not found within {args.match_timeout} s", file=sys.stderr)
                return 1
            try:
                found = node.get_publisher_names_and_types_by_node(name, ns)
            except Exception:  # not discovered yet
                found = []
            time.sleep(0.2)
        time.sleep(1.0)  # every publisher of the node announced
        found = node.get_publisher_names_and_types_by_node(name, ns)
        specs += [f"{t}={types[0]}" for t, types in found if t not in args.skip]
        print("listener: " + " ".join(sorted(t for t, _ in found if t not in args.skip)), flush=True)
    subs = []
    for spec in specs:
        topic, type_name = spec.split("=", 1)
        pkg, kind, cls = type_name.split("/")
        msg_type = getattr(importlib.import_module(f"{pkg}.{kind}"), cls)
        subs.append((topic, node.create_subscription(msg_type, topic, lambda _m: None, qos, raw=True)))
    deadline = time.monotonic() + args.match_timeout
    while not stop and any(s.get_publisher_count() < 1 for _, s in subs):
        if time.monotonic() > deadline:
            missing = [t for t, s in subs if s.get_publisher_count() < 1]
            print(f"listener: no publisher for {', '.join(missing)} within {args.match_timeout} s", file=sys.stderr)
            return 1
        time.sleep(0.05)
    bl.touch(args.ready)
    while not stop:
        time.sleep(0.1)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
