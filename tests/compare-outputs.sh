#!/usr/bin/env bash
# Runs every built-in scene and study with two `oif` binaries and compares what they write,
# file by file: byte for byte with `cmp`, except `summary.json` and `study.json`, which are
# compared with their timing fields (every key whose name ends in `seconds`) removed.
#
# Use it to show that a change of structure left the outputs bit-identical:
#
#   git worktree add /tmp/old OLD_COMMIT && (cd /tmp/old && cargo build --release -p oif-scenarios --bin oif)
#   cargo build --release -p oif-scenarios --bin oif
#   tests/compare-outputs.sh /tmp/old/target/release/oif target/release/oif /tmp/compare
#
# For a quicker check, `STEPS=N` runs each scene for N steps only (`oif run --steps N`) and
# `STUDIES=0` leaves the studies out.
#
# Exits 0 when every file of every scene and study agrees, 1 otherwise (listing what differs).
# The meshes of the ESPResSo scenes come from `--meshes` as usual (OIF_MESHES or the default).
set -euo pipefail
old=$(realpath "$1")
new=$(realpath "$2")
work=${3:-$(mktemp -d)}
mkdir -p "$work"
status=0

scenes=$("$new" list scenes)
studies=$("$new" list studies | awk '{print $1}')
[ "$scenes" = "$("$old" list scenes)" ] || { echo "the two binaries list different scenes"; status=1; }

run_both() { # kind name
    local kind=$1 name=$2 tag
    tag=$(echo "$kind-$name" | tr '/' '_')
    rm -rf "$work/old/$tag" "$work/new/$tag"
    # the exit status (3: a run that became unstable) is an output like any other
    local eo=0 en=0
    local limit=()
    [ "$kind" = run ] && [ -n "${STEPS:-}" ] && limit=(--steps "$STEPS")
    "$old" "$kind" "$name" "${limit[@]}" --out "$work/old/$tag" >"$work/old-$tag.log" 2>&1 || eo=$?
    "$new" "$kind" "$name" "${limit[@]}" --out "$work/new/$tag" >"$work/new-$tag.log" 2>&1 || en=$?
    if [ $eo -ne $en ]; then echo "DIFFER $kind $name: exit $eo (old) vs $en (new)"; status=1; fi
    python3 - "$work/old/$tag" "$work/new/$tag" "$kind $name" <<'PY' || status=1
import json, os, sys
old, new, label = sys.argv[1:4]

def files(root):
    out = set()
    for d, _, fs in os.walk(root):
        for f in fs:
            out.add(os.path.relpath(os.path.join(d, f), root))
    return out

def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if not k.endswith("seconds")}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v

a, b = files(old), files(new)
bad = []
if a != b:
    bad.append(f"file lists differ: only old {sorted(a - b)}, only new {sorted(b - a)}")
for f in sorted(a & b):
    pa, pb = os.path.join(old, f), os.path.join(new, f)
    if f.endswith(".json"):
        if strip(json.load(open(pa))) != strip(json.load(open(pb))):
            bad.append(f"{f} differs (timings removed)")
    elif open(pa, "rb").read() != open(pb, "rb").read():
        bad.append(f"{f} differs")
if bad:
    print(f"DIFFER {label}:")
    for x in bad:
        print("   ", x)
    sys.exit(1)
print(f"same   {label}: {len(a)} files")
PY
}

for s in $scenes; do run_both run "$s"; done
if [ "${STUDIES:-1}" != 0 ]; then
    for s in $studies; do run_both study "$s"; done
fi
[ $status -eq 0 ] && echo "all outputs identical" || echo "SOME OUTPUTS DIFFER"
exit $status
