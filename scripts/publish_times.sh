#!/usr/bin/env bash
# Thread CPU time of each Publisher.publish, per process and topic, during `biped bench graph` (lockstep):
# scripts/publish_timer/sitecustomize.py wraps rclpy's publish in every node process.
# Usage: scripts/publish_times.sh OUT_DIR [BENCH_GRAPH_ARGS...]   (default args: --seconds 4 --compose)
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
source scripts/env.sh
out=${1:?usage: scripts/publish_times.sh OUT_DIR [BENCH_GRAPH_ARGS...]}
shift
[ $# -gt 0 ] || set -- --seconds 4 --compose
mkdir -p "$out/times"
BIPED_PUBLISH_TIMES_DIR="$(realpath "$out/times")" PYTHONPATH="$PWD/scripts/publish_timer:$PYTHONPATH" \
    biped bench graph --floor-ticks 0 --out "$out/bench" "$@" | grep -E "^RTF|CPU per tick"
python - "$out/times" <<'PY'
import glob, json, sys
for f in sorted(glob.glob(sys.argv[1] + "/*.json")):
    d = json.load(open(f))
    name = next((a.rsplit("/", 1)[-1] for a in d["argv"][:2] if "/lib/biped_" in a), d["argv"][0])
    rows = sorted(d["stats"].items(), key=lambda kv: -kv[1][1])
    if not rows or rows[0][1][0] < 1000:  # not a 1 kHz publisher
        continue
    print(name)
    for topic, (n, ns) in rows[:8]:
        print(f"   {topic:30s} {n:6d} publishes, mean {ns / n / 1e3:6.1f} us")
PY
