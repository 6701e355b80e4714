#!/usr/bin/env bash
# Our criterion benchmarks and the Pinocchio 4.1 anchor, in one sitting, on the same
# core (taskset -c 1), and the ratio ours/Pinocchio per algorithm.
#   usage: benches/compare.sh [PINOCCHIO_CALLS_PER_REPEAT]   (default 1000000)
# Needs ../shared/anchors/pinocchio/run.sh beside the repository (it builds Pinocchio from
# PyPI's `pin` wheel once, into /tmp/pinocchio-anchor).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
export PATH="$HOME/.cargo/bin:$PATH"
anchor=../shared/anchors/pinocchio/run.sh
[ -f "$anchor" ] || { echo "compare.sh: $anchor not found" >&2; exit 1; }
out=$(mktemp -d)
cargo bench --bench model --no-run >/dev/null 2>&1
pin=""; command -v taskset >/dev/null && pin="taskset -c 1"
echo "== ours (criterion, pinned to cpu 1)"
$pin cargo bench --bench model 2>&1 | grep -E "^[a-z_]+ +time:" | tee "$out/ours.txt"
echo "== Pinocchio 4.1 (anchor)"
bash "$anchor" "${1:-1000000}" | tee "$out/pinocchio.txt"
python3 - "$out" <<'PY'
import json, os, re, sys
out = sys.argv[1]
ours = {}
for name in os.listdir("target/criterion"):
    est = os.path.join("target/criterion", name, "new", "estimates.json")
    if os.path.exists(est):
        ours[name] = json.load(open(est))["median"]["point_estimate"]
pin = {}
for line in open(os.path.join(out, "pinocchio.txt")):
    m = re.match(r"RESULT\s+(\S+)\s+(fixed|floating)\s+(\S+)\s+median\s+([\d.]+)", line)
    if m:
        pin[(m.group(2), m.group(3))] = float(m.group(4))
rows = [
    ("FK + CoM", "fk_com", ("fixed", "fk+com(POS,false)"), 0.8),
    ("CoM Jacobian", "com_jacobian", ("fixed", "jacCoM(q)"), 0.6),
    ("RNEA, fixed pelvis", "rnea_fixed", ("fixed", "rnea(q,v,a)"), 0.6),
    ("RNEA, floating pelvis", "rnea_floating", ("floating", "rnea(q,v,a)"), 0.6),
    ("Mass matrix (CRBA), fixed", "mass_matrix", ("fixed", "crba(q)"), 0.6),
    ("Mass matrix (CRBA), floating", "mass_matrix_floating", ("floating", "crba(q)"), None),
    ("Gravity vector, fixed", "gravity", ("fixed", "gravity(q)"), None),
]
print("\n| algorithm | ours (ns) | Pinocchio (ns) | ours/Pinocchio | target |")
print("| --- | ---: | ---: | ---: | ---: |")
for label, key, pkey, target in rows:
    o, p = ours.get(key), pin.get(pkey)
    ratio = f"{o / p:.2f}" if o and p else "n/a"
    t = f"≤ {target}" if target else ""
    print(f"| {label} | {o:.0f} | {p:.0f} | {ratio} | {t} |" if o and p else f"| {label} | {o} | {p} | n/a | {t} |")
o = ours.get("pendulum_forces")
print(f"| Pendulum forces (eqs 107–111) | {o:.1f} | — | — | ≤ 50 ns |")
PY
