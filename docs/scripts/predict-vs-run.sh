#!/usr/bin/env bash
# The run-time prediction of `oif check` against the run: for every built-in scene,
# predicted ms/step (oif check) against measured ms/step (oif run --steps CAP, summary.json
# wall_seconds / steps) per built-in scene
OIF=${OIF:-target/release/oif}
CAP=${CAP:-2000}
printf "| scene | steps run | predicted ms/step | measured ms/step | measured/predicted |\n|---|---|---|---|---|\n"
for s in $($OIF list scenes); do
  p=$($OIF check $s 2>/dev/null | sed -n 's/^predicted run time: .* for \([0-9]*\) steps (\([0-9.]*\) ms per step).*/\2/p')
  out=${TMPDIR:-/tmp}/oif-predict-vs-run/$(echo $s | tr / _)
  $OIF run $s --out $out --steps $CAP >/dev/null 2>&1; rc=$?
  python3 - "$s" "$p" "$out/summary.json" $rc <<'PY'
import json,sys
s,p,f,rc=sys.argv[1:]
d=json.load(open(f)); n=d['steps']; w=d['wall_seconds']
m=1e3*w/max(n,1); p=float(p)
print(f"| `{s}` | {n} | {p:.4f} | {m:.4f} | {m/p:.2f} |" + ("" if rc=="0" else f" exit {rc}"))
PY
done
