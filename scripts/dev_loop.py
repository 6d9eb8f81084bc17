"""Developer loop: the controller core with MuJoCo directly (no DDS). Usage: dev_loop.py GAIT VX SECONDS"""
import sys
import time

import mujoco
import numpy as np
from biped_mpc.controller import BipedController, ControllerConfig
from biped_mpc.planner import PlannerConfig

gait = sys.argv[1] if len(sys.argv) > 1 else "stand"
vx = float(sys.argv[2]) if len(sys.argv) > 2 else 0.0
dur = float(sys.argv[3]) if len(sys.argv) > 3 else 3.0
gt = "gt" in sys.argv
m = mujoco.MjModel.from_xml_path("src/biped_sim/biped_sim/models/scene.xml")
d = mujoco.MjData(m)
mujoco.mj_resetDataKeyframe(m, d, 0)
mujoco.mj_forward(m, d)
ctl = BipedController(ControllerConfig(planner=PlannerConfig(gait=gait), use_ground_truth=gt))
t0 = time.time()
log = []
for tick in range(int(dur * 1000)):
    q, dq = d.qpos[7:].copy(), d.qvel[6:].copy()
    quat = d.qpos[3:7].copy()
    gyro = d.sensordata[0:3].copy(); acc = d.sensordata[3:6].copy()
    R = d.xmat[1].reshape(3, 3)
    gtruth = (d.qpos[:3].copy(), quat, d.qvel[:3].copy(), R @ d.qvel[3:6])
    cmd = (min(vx, vx * tick / 1000.0), 0.0, 0.0)
    tau = ctl.step(tick, q, dq, quat, gyro, acc, cmd, (0.0, 0.0), gtruth)
    d.ctrl[:] = tau
    mujoco.mj_step(m, d)
    if tick % 100 == 0:
        e = ctl.estimate
        r = ctl.planner.last_result
        log.append((tick, d.qpos[:3].round(3), d.qvel[:3].round(2), e.linear_velocity.round(2), r.success, r.solve_time_ms))
        print(tick, d.qpos[:3].round(3), "v", d.qvel[:3].round(2), "est", e.position.round(3), e.linear_velocity.round(2),
              r.status, round(r.solve_time_ms, 2), np.abs(tau).max().round(1))
    if d.qpos[2] < 0.25:
        print("FELL at", tick)
        break
print("wall", time.time() - t0)
