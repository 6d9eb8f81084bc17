#!/usr/bin/env bash
# Where a lockstep tick's CPU goes, per node: runs `biped bench graph` (recorder on) and, once the graph is
# up, samples every node with py-spy for 6 s of wall time, then prints scripts/profile_summary.py's table.
# Usage: scripts/profile_graph.sh [OUT_DIR [BENCH_ARGS...]]   (default out/profile; needs `make setup`)
#   e.g. scripts/profile_graph.sh out/profile_composed --compose   (the estimator and low level in one process)
# With BENCH=realtime: the same during `biped bench realtime --seconds 14 --latency-steps 0` (composed by
# default), e.g. BENCH=realtime scripts/profile_graph.sh out/profile_realtime
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
source scripts/env.sh
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-78}
out=${1:-out/profile}
shift || true
rm -rf "$out" && mkdir -p "$out"
if [ "${BENCH:-graph}" = realtime ]; then
    biped bench realtime --seconds 14 --latency-steps 0 --out "$out/bench" --json "$out/bench.json" "$@" \
        > "$out/bench.log" 2>&1 &
    bench=$!
    # the plain-loop reference runs first: wait for the realtime graph's sim, then for it to be stepping
    for _ in $(seq 300); do pgrep -f "lib/biped_(sim/sim_node|bringup/sim_container)( [a-z_]*)* --ros-args" > /dev/null && break; sleep 0.2; done
    sleep 5
else
    biped bench graph --seconds 12 --floor-ticks 0 --out "$out/bench" --json "$out/bench.json" "$@" \
        > "$out/bench.log" 2>&1 &
    bench=$!
    sleep 25  # start-up and discovery: the sim is stepping by then
fi
for n in estimator_node lowlevel_node mpc_node sim_node recorder_node controller_container sim_container; do
    pid=$(pgrep -f "lib/biped_[a-z]*/$n( [a-z_]*)* --ros-args" | tail -1)
    [ -n "$pid" ] && py-spy record -p "$pid" -d 6 -r 200 -f raw -o "$out/$n.txt" --nonblocking > /dev/null 2>&1 &
done
wait $bench
shopt -s nullglob
python scripts/profile_summary.py "$out"/*_node.txt "$out"/*_container.txt
grep -E "RTF|real-time factor|CPU per" "$out/bench.log"
