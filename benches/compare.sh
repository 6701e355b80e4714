#!/usr/bin/env bash
# Our criterion benchmarks and the Pinocchio 4.1 anchor, in one sitting, on the same
# core (taskset -c 1), and the ratio ours/Pinocchio per algorithm:
#   - the general engine (benches/engine.rs) on the thesis robot's tree, Bolt, the
#     29-joint humanoid and Talos reduced, root fixed and free-flying, against Pinocchio's
#     own URDF models (the URDF robots through benches/pinocchio/, the anchor's copy with
#     the frame Jacobian, centroidal and one-contact rows); the contact QP in µs;
#   - the thesis robot through its own API (benches/model.rs: what the node calls).
#   usage: benches/compare.sh [PINOCCHIO_CALLS_PER_REPEAT]   (default 300000)
# The Pinocchio column needs the anchor script (BIPED_PINOCCHIO_ANCHOR, default
# ../shared/anchors/pinocchio/run.sh beside the repository, an optional test resource that
# builds Pinocchio from PyPI's `pin` wheel once); without it only our column is measured.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
export PATH="$HOME/.cargo/bin:$PATH"
anchor="${BIPED_PINOCCHIO_ANCHOR:-../shared/anchors/pinocchio/run.sh}"
have_anchor=1
[ -f "$anchor" ] || {
    have_anchor=0
    echo "compare.sh: no Pinocchio anchor at $anchor: skipping the Pinocchio column and the ratios (set BIPED_PINOCCHIO_ANCHOR)" >&2
}
N="${1:-300000}"
out=$(mktemp -d)
urdf=tests/data/gold/urdf
cargo bench --bench engine --bench model --no-run >/dev/null 2>&1
pin=""; command -v taskset >/dev/null && pin="taskset -c 1"
echo "== $(date -u '+%Y-%m-%d %H:%M UTC'), load average: $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) cores"
echo "== Pinocchio 4.1 (anchor), N=$N"
touch "$out/pinocchio.txt"
[ "$have_anchor" = 0 ] || {
    bash "$anchor" "$N" | sed 's/^RESULT/RESULT thesis/'
    # The URDF robots through the repository's extended copy of the anchor (the same
    # timing, plus the frame Jacobian, centroidal and one-contact rows on the named foot).
    ext=benches/pinocchio/run.sh
    bash "$ext" "$N" "$PWD/$urdf/bolt.urdf" FR_FOOT | sed 's/^RESULT/RESULT bolt/' || echo "compare.sh: the extended anchor failed" >&2
    bash "$ext" "$N" "$PWD/$urdf/simple_humanoid_classical.urdf" r_ankle | sed 's/^RESULT/RESULT humanoid/' || echo "compare.sh: the extended anchor failed" >&2
    bash "$ext" "$N" "$PWD/$urdf/talos_reduced.urdf" right_sole_link | sed 's/^RESULT/RESULT talos/' || echo "compare.sh: the extended anchor failed" >&2
} | grep '^RESULT' | tee "$out/pinocchio.txt"
echo "== ours (criterion, pinned to cpu 1)"
$pin cargo bench --bench engine 2>&1 | grep -E "time:|solver iterations|refused" | tee "$out/ours.txt"
$pin cargo bench --bench model 2>&1 | grep -E "time:" | tee -a "$out/ours.txt"
echo "== load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
python3 - "$out" <<'PY'
import json, os, re, sys
out = sys.argv[1]
def median(path):
    est = os.path.join("target/criterion", path, "new", "estimates.json")
    return json.load(open(est))["median"]["point_estimate"] if os.path.exists(est) else None
pin = {}
for line in open(os.path.join(out, "pinocchio.txt")):
    m = re.match(r"RESULT\s+(\S+)\s+\S+\s+(fixed|floating)\s+(\S+)\s+median\s+([\d.]+)", line)
    if m:
        pin[(m.group(1), m.group(2), m.group(3))] = float(m.group(4))
algos = [("FK + CoM", "fk_com", "fk+com(POS,false)"), ("CoM Jacobian", "com_jacobian", "jacCoM(q)"),
         ("RNEA", "rnea", "rnea(q,v,a)"), ("Mass matrix (CRBA)", "crba", "crba(q)"), ("Gravity vector", "gravity", "gravity(q)"),
         ("Frame Jacobian (a foot)", "frame_jacobian", "frameJac(q)"), ("Centroidal map + momentum", "centroidal", "ccrba(q,v)"),
         ("Centroidal momentum rate", "momentum_rate", "dhg(q,v,a)"), ("Contact ID, one flat contact", "contact_one", "contact1(q,v,a)")]
print("\n### The general engine (`cargo bench --bench engine`)\n")
print("| robot | root | algorithm | ours (ns) | Pinocchio (ns) | ours/Pinocchio |")
print("| --- | --- | --- | ---: | ---: | ---: |")
for robot in ("thesis", "bolt", "humanoid", "talos"):
    for mode in ("fixed", "floating"):
        for label, key, pkey in algos:
            o, p = median(f"{robot}_{mode}/{key}"), pin.get((robot, mode, pkey))
            if o is None and p is None:
                continue
            r = f"{o / p:.2f}" if o and p else "n/a"
            print(f"| {robot} | {mode} | {label} | {o:.0f} | {p:.0f} | {r} |" if o and p else f"| {robot} | {mode} | {label} | {o} | {p} | n/a |")
print("\n### Contact QP (friction pyramid, CoP in the sole; `cargo bench --bench engine`)\n")
print("| robot | contacts | ours (µs) | solver iterations |")
print("| --- | --- | ---: | --- |")
notes = {}
for line in open(os.path.join(out, "ours.txt")):
    m = re.match(r"(\S+)_floating/(qp_one|qp_two): (.*)", line)
    if m:
        notes[(m.group(1), m.group(2))] = m.group(3).strip()
for robot in ("thesis", "bolt", "humanoid", "talos"):
    for key, label in (("qp_one", "one"), ("qp_two", "two")):
        o, note = median(f"{robot}_floating/{key}"), notes.get((robot, key))
        if o is not None or note is not None:
            print(f"| {robot} | {label} | {o / 1000:.1f} | {note} |" if o else f"| {robot} | {label} | n/a | {note} |")
rows = [
    ("FK + CoM", "fk_com", ("fixed", "fk+com(POS,false)")),
    ("CoM Jacobian", "com_jacobian", ("fixed", "jacCoM(q)")),
    ("RNEA, fixed pelvis", "rnea_fixed", ("fixed", "rnea(q,v,a)")),
    ("RNEA, floating pelvis", "rnea_floating", ("floating", "rnea(q,v,a)")),
    ("Mass matrix (CRBA), fixed", "mass_matrix", ("fixed", "crba(q)")),
    ("Mass matrix (CRBA), floating", "mass_matrix_floating", ("floating", "crba(q)")),
    ("Gravity vector, fixed", "gravity", ("fixed", "gravity(q)")),
]
print("\n### The thesis robot through its own API (`cargo bench --bench model`)\n")
print("| algorithm | ours (ns) | Pinocchio (ns) | ours/Pinocchio |")
print("| --- | ---: | ---: | ---: |")
for label, key, (mode, pkey) in rows:
    o, p = median(key), pin.get(("thesis", mode, pkey))
    print(f"| {label} | {o:.0f} | {p:.0f} | {o / p:.2f} |" if o and p else f"| {label} | {o} | {p} | n/a |")
o = median("pendulum_forces")
print(f"| Pendulum forces (eqs 107–111) | {o:.1f} | — | — |")
PY
