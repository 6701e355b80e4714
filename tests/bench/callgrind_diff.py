"""Per-message cost of the node from two callgrind profiles of the same load at different
durations (tests/bench/profile_callgrind.sh 100:10, then 100:30): startup and warm-up
cancel out in the difference.

    python tests/bench/callgrind_diff.py SHORT.out LONG.out MESSAGES [TOP]

MESSAGES: how many more JointStates the long run processed (e.g. 2000 for 100 Hz × 20 s
more). Prints instructions per message by group (self cost: the model library, the
node's glue, RustDDS, CDR serialization, allocator and memcpy, other) and the top
functions (inclusive). Needs callgrind_annotate (valgrind).
"""

from __future__ import annotations

import re
import subprocess
import sys

LINE = re.compile(r"^\s*([\d,]+)\s+\(\s*[\d.]+%\)\s+(.*?)\s*(\[[^\]]*\])?\s*$")


def annotate(path: str, inclusive: bool) -> dict[str, int]:
    out = subprocess.run(["callgrind_annotate", f"--inclusive={'yes' if inclusive else 'no'}",
                          "--threshold=100", path], capture_output=True, text=True, check=True).stdout
    costs: dict[str, int] = {}
    for line in out.splitlines():
        m = LINE.match(line)
        if not m or "PROGRAM TOTALS" in line:
            continue
        name = m.group(2)
        name = name.split(":", 1)[1] if name.startswith(("???:", "./")) or ":" in name[:60] else name
        costs[name] = costs.get(name, 0) + int(m.group(1).replace(",", ""))
    return costs


def group(fn: str) -> str:
    if fn.startswith("biped_model::") or "<biped_model::" in fn:
        return "model library (biped_dynamics)"
    if "biped_dynamics_node" in fn:
        return "node glue (biped_dynamics_node)"
    if "cdr_encoding" in fn or fn.startswith("serde") or "serde_core" in fn or "speedy" in fn:
        return "serialization (CDR, speedy)"
    if "rustdds" in fn or "ros2_client" in fn or "mio" in fn:
        return "RustDDS / ros2-client"
    if any(k in fn for k in ("malloc", "free", "calloc", "realloc", "memcpy", "memmove", "memset",
                             "alloc::", "RawVec", "drop_in_place", "bytes::")):
        return "allocation, copies, drops"
    return "other (std, hashing, time, netlink, ...)"


def main() -> int:
    if len(sys.argv) < 4:
        print(__doc__)
        return 2
    short, long_, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
    top = int(sys.argv[4]) if len(sys.argv) > 4 else 25
    s_self, l_self = annotate(short, False), annotate(long_, False)
    s_inc, l_inc = annotate(short, True), annotate(long_, True)
    groups: dict[str, int] = {}
    for fn in set(s_self) | set(l_self):
        d = l_self.get(fn, 0) - s_self.get(fn, 0)
        groups[group(fn)] = groups.get(group(fn), 0) + d
    total = sum(groups.values())
    print(f"user-space instructions per JointState: {total / n:,.0f} (callgrind Ir; kernel time not included)")
    print()
    print("| group (self cost) | Ir per message | share |")
    print("| --- | --- | --- |")
    for g, d in sorted(groups.items(), key=lambda kv: -kv[1]):
        print(f"| {g} | {d / n:,.0f} | {100 * d / total:.1f} % |")
    print()
    print("| function (inclusive) | Ir per message |")
    print("| --- | --- |")
    diffs = sorted(((l_inc.get(fn, 0) - s_inc.get(fn, 0), fn) for fn in set(s_inc) | set(l_inc)), reverse=True)
    for d, fn in diffs[:top]:
        print(f"| `{fn[:110]}` | {d / n:,.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
