#!/usr/bin/env bash
# GPU step of two trees in alternating processes on one machine (the device tool's copy of this
# working tree and an older tree beside it), ROUNDS rounds (4) of TRIALS trials (32768), paper subsets and 41 markers.
# Usage on the GPU machine, Warp staged (bash ../shared/device/stage-warp.sh):
#   OLD_TREE=.dev/base OLD_COMMIT=f2e9aa6 NEW_COMMIT=$(git rev-parse --short HEAD) bash benchmarks/gpu_compare.sh
# where .dev/base holds `git archive OLD_COMMIT mdcwarp benchmarks conf`, carried with the call.
# JSON lines go to $OUT/old.jsonl and $OUT/new.jsonl; the last lines print the medians.
set -u
ROOT=$PWD
OUT=${OUT:-/tmp/gpu_compare}
mkdir -p "$OUT"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
for i in $(seq 1 "${ROUNDS:-4}"); do
  for side in old new; do
    if [ $side = old ]; then dir=$ROOT/$OLD_TREE; commit=$OLD_COMMIT; else dir=$ROOT; commit=$NEW_COMMIT; fi
    (cd "$dir" && MDCWARP_COMMIT=$commit PYTHONPATH=/tmp/site:/tmp/site2:$dir \
       python3 benchmarks/gpu_throughput.py --device cuda:0 --trials "${TRIALS:-32768}" --only paper,full41 --no-mujoco-warp --repeats 5) \
       2>&1 | grep '^{' | sed "s/}$/, \"process\": $i}/" >> "$OUT/$side.jsonl"
  done
  echo "round $i done $(date +%T)"
done
python3 - "$OUT" <<'PY'
import json, statistics, sys
out = sys.argv[1]
for side in ("old", "new"):
    rows = [json.loads(l) for l in open(f"{out}/{side}.jsonl")]
    for h in ("paper", "full41"):
        v = [1e9 * r["median_s_per_trial_step"] for r in rows if r.get("hierarchy") == h and r["bench"] == "dmc_step"]
        if v:
            print(side, h, "median %.2f ns over %d processes:" % (statistics.median(v), len(v)), " ".join("%.2f" % x for x in v))
PY
