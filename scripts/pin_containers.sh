#!/usr/bin/env bash
# Pin the next graph's two processes, every thread, to one core each (taskset -a), as soon as they start:
# sim_container to core SIM_CPU, controller_container to core CTRL_CPU. An experiment on thread placement
# (README, "Issue 12 on today's machine"): each process's Fast DDS receiving thread then shares its core
# with that process's main thread only.
# Usage: scripts/pin_containers.sh SIM_CPU CTRL_CPU & biped bench graph --floor-ticks 0 --seconds 6 --out OUT
#        python scripts/lockstep_timeline.py OUT/bag
sim_cpu=${1:?usage: scripts/pin_containers.sh SIM_CPU CTRL_CPU}
ctrl_cpu=${2:?usage: scripts/pin_containers.sh SIM_CPU CTRL_CPU}
done_s=0; done_c=0
for _ in $(seq 1200); do  # 60 s
    if [ $done_s = 0 ]; then
        p=$(pgrep -f "lib/biped_bringup/sim_container" | head -1)
        [ -n "$p" ] && taskset -a -cp "$sim_cpu" "$p" > /dev/null && done_s=1
    fi
    if [ $done_c = 0 ]; then
        p=$(pgrep -f "lib/biped_mpc/controller_container" | head -1)
        [ -n "$p" ] && taskset -a -cp "$ctrl_cpu" "$p" > /dev/null && done_c=1
    fi
    if [ $done_s = 1 ] && [ $done_c = 1 ]; then echo "pinned"; exit 0; fi
    sleep 0.05
done
echo "pin_containers: the containers did not start within 60 s" >&2
exit 1
