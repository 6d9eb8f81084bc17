"""Developer loop: the controller core with the simulator core directly (no DDS), for fast tuning.

Usage: dev_loop.py GAIT VX SECONDS [key=value ...]
  keys: vy, wz, model, roll, pitch (deg), gt=1, every (ticks)
"""

import sys
import time

import numpy as np
from biped_mpc.controller import BipedController, ControllerConfig
from biped_mpc.mpc import MpcConfig
from biped_mpc.planner import PlannerConfig
from biped_mpc.state import quat_to_rot, rot_to_rpy
from biped_sim.simulator import SimConfig, Simulator

gait = sys.argv[1]
vx_cmd = float(sys.argv[2])
dur = float(sys.argv[3])
kv = dict(a.split("=") for a in sys.argv[4:])
vy_cmd, wz_cmd = float(kv.get("vy", 0)), float(kv.get("wz", 0))
posture = np.radians([float(kv.get("roll", 0)), float(kv.get("pitch", 0))])
every = int(kv.get("every", 300))
cfg = ControllerConfig(planner=PlannerConfig(gait=gait, mpc=MpcConfig(model=int(kv.get("model", 3)))),
                       use_ground_truth=kv.get("gt") == "1")
sim = Simulator(SimConfig())
ctl = BipedController(cfg)
t0 = time.time()
vx_hist = []
for tick in range(int(dur * 1000)):
    st, gt = sim.state(), sim.ground_truth()
    ramp = min(1.0, tick / 1000.0)
    cmd = (vx_cmd * ramp, vy_cmd * ramp, wz_cmd * ramp)
    tau = ctl.step(tick, st.q, st.dq, st.quat, st.gyro, st.accel, cmd, posture if tick > 500 else (0, 0),
                   (gt.pos, gt.quat, gt.linvel, quat_to_rot(gt.quat) @ gt.angvel))
    sim.step(tau)
    vx_hist.append(gt.linvel.copy())
    if tick % every == 0:
        e = ctl.estimate
        r = ctl.planner.last_result
        rpy = np.degrees(rot_to_rpy(e.rotation))
        print(f"{tick:5d} p {np.round(gt.pos, 3)} v {np.round(gt.linvel, 2)} "
              f"est_v {np.round(e.linear_velocity, 2)}"
              f" rpy {np.round(rpy, 1)} {r.status} {r.solve_time_ms:.2f}ms |tau| {np.abs(tau).max():.1f}")
    if sim.fallen:
        print("FELL at", tick)
        break
v = np.array(vx_hist)
print("wall", round(time.time() - t0, 1), "mean v last 2 s", np.round(v[-2000:].mean(axis=0), 3))
