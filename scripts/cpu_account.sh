#!/usr/bin/env bash
# Where a node's main-thread CPU goes: runs `biped bench graph` with scripts/cpu_account/sitecustomize.py
# loaded into every node, then prints per node the CPU per sim tick of its subscription callbacks and, inside
# them, of its publishes (time.thread_time), beside the bench's main-thread CPU per tick.
# Usage: scripts/cpu_account.sh [OUT_DIR] [bench graph options]   (default out/cpu_account; needs make setup)
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
source scripts/env.sh
out=${1:-out/cpu_account}
shift || true
rm -rf "$out" && mkdir -p "$out/nodes" && out=$(realpath "$out")
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-78}
PYTHONPATH="$PWD/scripts/cpu_account:$PYTHONPATH" BIPED_CPU_ACCOUNT="$out/nodes" \
    biped bench graph --seconds 4 --floor-ticks 0 --json "$out/bench.json" "$@" > "$out/bench.log" 2>&1 \
    || { echo "bench graph failed: $out/bench.log"; exit 1; }
python - "$out" <<'PY'
import glob
import json
import sys

out = sys.argv[1]
bench = json.load(open(f"{out}/bench.json"))
ticks = round(bench["seconds"] * 1000)  # the run's sim ticks (start-up ticks excluded, warm-up included)
print(f"RTF {bench['rtf']}; main-thread CPU per tick (bench): {bench['cpu_main_thread_ms_per_tick']}")
for path in sorted(glob.glob(f"{out}/nodes/*.json")):
    a = json.load(open(path))
    name = path.split("/")[-1].split(".")[0]
    print(f"  {name:17s} callbacks {a['callbacks'] * 1e3 / ticks:.3f} ms/tick, of which publish "
          f"{a['publish'] * 1e3 / ticks:.3f} ({a['n_cb']} callbacks, {a['n_pub']} publishes)")
PY
