"""``sim_node``: the MuJoCo simulator as a ROS 2 node (thin shell around ``biped_sim.simulator``).

Publishes every tick (1 ms of sim time): /clock, /joint_states, /imu, /ground_truth/odom (and /foot_switches,
the feet's contact switches, with ``foot_switches`` true); /tf every
``tf_period`` of sim time, /tf_static and /robot_description once, latched (biped_ros.frames);
/diagnostics at ``diagnostics_period`` of sim time; /sim/events (std_msgs/String, one JSON object per message:
fall, divergence, push, timeout, done). Subscribes /joint_command (biped_msgs/JointCommand).

Synchronisation (docs/DESIGN.md):
- lockstep: state k is published; the command with tick == k steps the simulation k -> k + 1 inside the
  /joint_command callback, which publishes state k + 1 right away. A wall timer counts a timeout when no such
  command came within ``lockstep_timeout`` s (the last valid command is then applied). Before the first
  command the sim does not step and re-publishes state 0 every 0.1 s wall (biped_core.lockstep.StepGate).
  Safe when the commands stop (a dead or stopped controller node): the simulated world holds still while
  the sim waits (nothing moves between two steps), and from the second consecutive timeout on it steps
  with joint damping -stale_damping dq instead of the last command ("stale_steps" in /diagnostics).
- realtime: a 1 kHz wall timer steps with the last valid command, taken right before each step (the
  /joint_command subscription is not waited on: biped_ros.spin `self_taken`, so a command that came since the
  last step is used by this one, and costs no wake-up of its own). Pacing: biped_sim.pacing; a sim that
  runs late steps at most ``max_catch_up_ticks`` per callback (default 1: never faster than the wall clock,
  the lag beyond given up and counted as "slipped_ticks", the reported real-time factor then below 1).
  With ``real_time_factor`` r < 1 it steps r sim seconds per wall second (a timer every 1/r ms), a
  slowed-down realtime for a machine too slow for real time. As in lockstep, the sim does not step before
  the first valid command (state 0 re-published every 0.1 s wall meanwhile) and its wall clock starts
  then: otherwise the robot fell under zero torque while the controller nodes were still starting. No
  valid command for ``command_timeout`` s wall (one MPC period) -> joint damping until one comes
  ("stale_steps").

Who may command: with the run key in the environment (``biped run``: biped_core.authority) a /joint_command
without this run's MAC ("unsigned": any publisher outside the run) or with a wrong one ("forged") is refused
like a bad one, counted per cause; without the key (nodes started by hand) every publisher is taken.

Bad commands: a /joint_command whose names are not the model's joints, whose length is wrong or whose efforts
are not finite is refused (counted per cause in /diagnostics, logged throttled; biped_ros.refusals): in
lockstep it does not step the sim (the valid command of that tick, or the lockstep timeout, does), in realtime
the last valid command stays. A callback that raises is a counted "exception" refusal, never a dead node.
Published state that is not finite is never sent (counted; the sim's divergence check ends the run).

Exit codes: 0 at ``duration`` (after a "done" event) or on Ctrl-C, 1 on divergence, 2 on a bad parameter.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import json  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from typing import Any  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import rclpy  # noqa: E402
import yaml  # noqa: E402
from biped_core.authority import Authority  # noqa: E402
from biped_core.cdr import JointCommandFields, known_names, read_joint_command  # noqa: E402
from biped_core.lockstep import CommandVerdict, StepGate  # noqa: E402
from biped_core.ticks import tick_to_sec_nanosec  # noqa: E402
from biped_core.validate import Refusal  # noqa: E402
from biped_ros.authority import verify_command_fields  # noqa: E402
from biped_ros.diagnostics import REFUSALS_ERROR, DiagnosticsPublisher, Status, level_of  # noqa: E402
from biped_ros.frames import ODOM_FRAME, TfPublisher  # noqa: E402
from biped_ros.node import (  # noqa: E402
    CONTROL_QOS,
    NODE_OPTIONS,
    STREAM_PUBLISHER_QOS,
    WALL_CLOCK,
    fast_publisher,
    fast_subscription,
    stream_qos,
)
from biped_ros.params import declare_config  # noqa: E402
from biped_ros.refusals import RefusalCounter  # noqa: E402
from biped_ros.spin import spin, take_now  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import ExternalShutdownException  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from biped_msgs.msg import FootContacts, FootSwitches, JointCommand  # noqa: E402
from biped_sim.command_age import CommandAgeHistogram  # noqa: E402
from biped_sim.node_config import SimNodeConfig  # noqa: E402
from biped_sim.pacing import RealtimePacer  # noqa: E402
from biped_sim.simulator import (  # noqa: E402
    CONTACT_FORCE_N,
    DT,
    CommandStatus,
    SimulationDiverged,
    Simulator,
    pushes_from_list,
)
from biped_sim.state_cdr import (  # noqa: E402
    ClockCdr,
    FootContactsCdr,
    FootSwitchesCdr,
    ImuCdr,
    JointStateCdr,
    OdometryCdr,
)
from biped_sim.terrain import load_terrain  # noqa: E402
from biped_sim.urdf import BASE_LINK, KinematicTree, robot_urdf  # noqa: E402

REPUBLISH_PERIOD = 0.1  # s wall, state 0 re-published until the first command (discovery)
WATCH_PERIOD = 0.02  # s wall, how often the lockstep timeout is checked


_COMMAND_CAUSES = {CommandStatus.REFUSED_NAMES: "names", CommandStatus.REFUSED_LENGTH: "length",
                   CommandStatus.REFUSED_NONFINITE: "non_finite"}


class SimStop(Exception):
    """Raised inside a callback to leave spin() with an exit code."""

    def __init__(self, code: int) -> None:
        super().__init__(code)
        self.code = code


def _parse_pushes(text: str) -> Any:
    """Pushes parameter: '' (none), a YAML/JSON list, or the path of a YAML file holding one."""
    if not text.strip():
        return []
    if os.path.isfile(text):
        with open(text) as f:
            return yaml.safe_load(f) or []
    return yaml.safe_load(text)


class SimNode(Node):
    def __init__(self) -> None:
        # no parameter services (biped_ros.node.NODE_OPTIONS): parameters are fixed for the run
        super().__init__("sim_node", **NODE_OPTIONS)
        p = self._declare_params()
        self.sync: str = p.sync
        self.timeout: float = p.lockstep_timeout
        self.duration_ticks: int = round(p.duration / DT)
        self.diag_every: int = round(p.diagnostics_period / DT)
        self.min_state_subscribers: int = int(p.min_state_subscribers)
        self.wait_for_nodes = frozenset(n.strip() for n in p.wait_for_nodes.split(",") if n.strip())
        self.stale_damping: float = p.stale_damping
        self.rtf: float = p.real_time_factor  # realtime: sim s per wall s
        self.command_timeout: float = p.command_timeout / self.rtf  # s wall
        self.held_steps = 0  # lockstep: consecutive timeout steps (no command came)
        self.stale_steps = 0  # steps with the stale-command damping
        self.last_cmd_wall = 0.0  # realtime: time.monotonic() of the last valid command
        self._stale = False  # the last held step was damped

        self.sim = Simulator(self.config)
        self.names = list(self.sim.joint_names)
        self.known_names = known_names(self.names)  # /joint_command is taken raw (biped_core.cdr)
        self.recorder = None
        if p.render_video:
            from biped_sim.render import VideoRecorder

            self.recorder = VideoRecorder(self.sim.model, p.render_video, fps=p.render_fps,
                                          width=p.render_width, height=p.render_height)

        qos = STREAM_PUBLISHER_QOS
        self.pub_clock = fast_publisher(self, Clock, "/clock", qos)
        self.pub_js = fast_publisher(self, JointState, "/joint_states", qos)
        self.pub_imu = fast_publisher(self, Imu, "/imu", qos)
        self.pub_odom = fast_publisher(self, Odometry, "/ground_truth/odom", qos)
        self.pub_contact = fast_publisher(self, FootContacts, "/ground_truth/foot_contact", qos)
        # the feet's contact switches: a sensor (the controller may read it), unlike the ground truth above
        self.pub_switches = fast_publisher(self, FootSwitches, "/foot_switches", qos) \
            if self.config.foot_switches else None
        self.pub_diag = fast_publisher(self, DiagnosticArray, "/diagnostics", CONTROL_QOS)
        self.diag = DiagnosticsPublisher(self.pub_diag, "sim_node: simulator", self._status, self.diag_every,
                                         hardware_id="mujoco")
        self.pub_events = fast_publisher(self, String, "/sim/events", qos)
        self.refusals = RefusalCounter(self.get_logger())
        self.auth = Authority.from_env()  # only the run's own low level may command (biped_core.authority)
        self.cmd_sub = fast_subscription(
            self, JointCommand, "/joint_command",
            self.refusals.guard("/joint_command", self._on_command, passthrough=(SimStop,)),
            stream_qos(self.sync), raw=True)
        # realtime: the newest command is taken at each step (_on_realtime_tick), not on its own wake-up
        self.self_taken = frozenset({(self.get_name(), "/joint_command")}) if self.sync == "realtime" \
            else frozenset()

        # the per-tick messages as CDR laid out once, rewritten each tick and published as bytes
        # (biped_sim.state_cdr: rclpy's per-field conversion was half of each publish's CPU)
        self.cdr_clock = ClockCdr()
        # the joints are of the robot rooted at base_link (its URDF)
        self.cdr_js = JointStateCdr(self.names, BASE_LINK)
        self.cdr_imu = ImuCdr("imu")
        self.cdr_odom = OdometryCdr(ODOM_FRAME, BASE_LINK)
        self._quat_inv, self._linvel_body = np.zeros(4), np.zeros(3)
        self.cdr_contact = FootContactsCdr(CONTACT_FORCE_N)
        self.cdr_switches = FootSwitchesCdr(BASE_LINK, CONTACT_FORCE_N)
        self.m_event = String()
        self.tf = TfPublisher(self, robot_urdf(), KinematicTree(self.sim.model), round(p.tf_period / DT))

        # counts stale commands (not of the awaited tick), repeated ones (answers to the copies of tick 0 the
        # sim re-publishes while it waits at the start) and lockstep timeouts
        self.gate = StepGate(self.timeout, time.monotonic())
        self.pacer = RealtimePacer(self.rtf, p.max_catch_up_ticks)  # realtime: ticks due per timer callback
        self.first_step_wall: float | None = None  # time.monotonic() after the first step
        self.diverged = False
        self._ready_republished = False  # state 0 re-published once the subscribers matched (see below)
        self.cmd_age = CommandAgeHistogram()  # age of the applied command per step (ticks)
        self.cmd_tick = -1  # the state tick the command now applied answered (-1: none yet)
        self.last_cmd = np.zeros(self.sim.n)

        self._publish_state()
        self.diag.on_tick(0)  # the window of tick 0: then one status at every diagnostics_period of sim time
        self.create_timer(REPUBLISH_PERIOD, self._republish_before_first, clock=WALL_CLOCK)
        if self.sync == "lockstep":
            if self.timeout > 0.0:
                self.create_timer(WATCH_PERIOD, self._watch_timeout, clock=WALL_CLOCK)
        else:  # the pacer's clock starts at the first valid command
            self.create_timer(DT / self.rtf, self._on_realtime_tick, clock=WALL_CLOCK)
        self.get_logger().info(
            f"sim_node: {self.sync}, terrain {p.terrain_file or 'flat'}, "
            f"{len(self.config.pushes)} push(es), duration {p.duration} s"
        )

    # ------------------------------------------------------------------ parameters
    def _declare_params(self) -> SimNodeConfig:
        """sim_node's parameters (biped_sim.node_config), and the simulator's config they describe."""
        p = declare_config(self, SimNodeConfig)
        self.config = p.sim_config(load_terrain(p.terrain_file), pushes_from_list(_parse_pushes(p.pushes)))
        return p

    # ------------------------------------------------------------------ commands and stepping
    def _subscribers_ready(self) -> bool:
        """Before the first step: are `min_state_subscribers` matched on /joint_states (the estimator, and a
        recorder if one is meant to see tick 0), among them every node of `wait_for_nodes`? Until then the
        sim holds at tick 0 and re-publishes it.
        The first time they are, the command at hand may answer a state 0 published before the last of
        them (often the recorder) matched, which would then miss tick 0: state 0 is published once more
        for all of them and the sim steps on an answer to that copy instead."""
        if self.pub_js.get_subscription_count() < self.min_state_subscribers:
            return False
        if self.wait_for_nodes and not self.wait_for_nodes <= {
                i.node_name for i in self.get_subscriptions_info_by_topic("/joint_states")}:
            return False  # e.g. the live view matched before the recorder
        if not self._ready_republished:
            self._ready_republished = True
            self._publish_state()
            return False
        return True

    def _on_command(self, raw: bytes) -> None:
        if not self.gate.listening(self._subscribers_ready):
            return
        msg = read_joint_command(raw, self.known_names)
        if isinstance(msg, Refusal):  # bytes that are no JointCommand: refused like a bad command
            self.refusals.refuse("/joint_command", msg)
            self._refused_command()
            return
        status, tau = self.sim.check_command(msg.effort, msg.names)
        if tau is not None and self.refusals.refused(verify_command_fields(self.auth, msg), "/joint_command"):
            return  # not from this run's low level: as if it never came
        if tau is None:  # refused: in lockstep the valid command of this tick (or the timeout) steps
            self._log_refused(status, msg)
            self._refused_command()
            return
        if self.sync == "lockstep":
            if self.gate.offer_command(int(msg.tick), self.sim.tick) is not CommandVerdict.STEP:
                return
            k = self.sim.tick
            self.cmd_tick = int(msg.tick)
            self.held_steps = 0

            def step() -> None:
                self.sim.step(tau)
                self._count_age(k)

            self._guarded(step)
        else:
            self.last_cmd = tau
            self.last_cmd_wall = time.monotonic()
            self.cmd_tick = int(msg.tick)
            if not self.gate.started:
                self.gate.start()
                self.pacer.start(time.monotonic())

    def _refused_command(self) -> None:
        """Count a refused command; realtime without hold_last_valid: zero torque until a valid one."""
        self.sim.counters.refused_commands += 1
        if self.sync != "lockstep" and not self.config.hold_last_valid:
            self.last_cmd = np.zeros(self.sim.n)

    def _log_refused(self, status: CommandStatus, msg: JointCommandFields) -> None:
        """Count (per cause) and log, throttled, a refused command."""
        cause = _COMMAND_CAUSES.get(status, "value")
        self.refusals.refuse("/joint_command", Refusal(
            cause, f"tick {msg.tick}: {status.name} ({len(msg.names)} names, {len(msg.effort)} efforts); "
            f"expected the {self.sim.n} joints {self.names[:2]}... with finite efforts"))

    def _step_held(self) -> None:
        """One step without a new command: the last valid one, or the stale-command damping (docstring)."""
        k = self.sim.tick
        if self.sync == "realtime":
            stale = time.monotonic() - self.last_cmd_wall > self.command_timeout
            tau = self.last_cmd
        else:
            self.held_steps += 1
            stale = self.held_steps >= 2
            tau = self.sim.last_valid
        if stale:
            self.stale_steps += 1
            if not self._stale:
                self.get_logger().warning(f"tick {k}: no /joint_command: joint damping until commands return")
            tau = -self.stale_damping * self.sim.state().dq
        self._stale = stale
        self.sim.step(tau)
        self._count_age(k)

    def _count_age(self, k: int) -> None:
        """The step from tick k applied the command answering state `cmd_tick`: k - cmd_tick ticks old."""
        if self.cmd_tick >= 0:
            self.cmd_age.add(k - self.cmd_tick)

    def _after_step(self) -> None:
        sim = self.sim
        if self.first_step_wall is None:  # the sim's own pace is measured from its first step on
            self.first_step_wall = time.monotonic()
        if sim.events:
            for ev in sim.pop_events():
                self._event(ev)
        if self.recorder is not None:
            self.recorder.maybe_capture(sim.data, sim.t)
        self.diag.on_tick(sim.tick)
        self._publish_state()
        self.gate.stepped(time.monotonic())
        if self.duration_ticks and sim.tick >= self.duration_ticks:
            self._publish_diagnostics()
            self._event({"event": "done", "t": sim.t, "tick": sim.tick})
            raise SimStop(0)

    def _republish_before_first(self) -> None:
        if not self.gate.started:
            self._publish_state()
        self.diag.heartbeat()  # while the sim waits (for its first command, or in a lockstep timeout)

    def _watch_timeout(self) -> None:
        if self.gate.expired(time.monotonic()):
            n = self.gate.timeouts
            self._event({"event": "timeout", "t": self.sim.t, "tick": self.sim.tick, "count": n})
            self.get_logger().warning(
                f"no /joint_command for tick {self.sim.tick} within {self.timeout} s: stepping with the "
                f"last valid command (timeouts: {n})"
            )
            self._guarded(self._step_held)

    def _on_realtime_tick(self) -> None:
        take_now(self.cmd_sub, self)  # the commands that came since the last step (the first starts it)
        for i in range(self.pacer.due(time.monotonic(), self.sim.tick)):
            if i:
                take_now(self.cmd_sub, self)  # catching up: the newest command for each step
            self._guarded(self._step_held)

    def _guarded(self, step: Any) -> None:
        try:
            step()
        except SimulationDiverged as e:
            self.diverged = True
            self.get_logger().error(str(e))
            for ev in self.sim.pop_events():
                self._event(ev)
            self._publish_diagnostics()
            raise SimStop(1) from e
        self._after_step()

    # ------------------------------------------------------------------ publishing
    def _event(self, ev: dict[str, Any]) -> None:
        if ev["event"] in ("fall", "divergence"):
            self.get_logger().warning(f"event: {ev}")
        self.m_event.data = json.dumps(ev)
        self.pub_events.publish(self.m_event)

    def _publish_state(self) -> None:
        sim = self.sim
        k = sim.tick
        st = sim.state()
        gt = sim.ground_truth()
        if not self.refusals.check_finite("/joint_states", st.q, st.dq, st.tau, st.quat, st.gyro, st.accel,
                                          gt.pos, gt.quat, gt.linvel, gt.angvel):
            return  # never on the graph (a diverging sim raises SimulationDiverged on its next step)
        sec, nsec = tick_to_sec_nanosec(k)

        # the estimator's inputs first (the lockstep's critical path), then /clock and the ground truth
        if self.pub_switches is not None and st.foot_switch is not None:
            self.pub_switches.publish(self.cdr_switches.encode(sec, nsec, st.foot_switch))
        self.pub_js.publish(self.cdr_js.encode(sec, nsec, st.q, st.dq, st.tau))
        self.pub_imu.publish(self.cdr_imu.encode(sec, nsec, st.quat, st.gyro, st.accel))
        self.pub_clock.publish(self.cdr_clock.encode(sec, nsec))
        # nav_msgs/Odometry: the twist in child_frame_id (base_link); MuJoCo's free joint gives the linear
        # velocity in the world (odom) frame and the angular one in the body frame already
        mujoco.mju_negQuat(self._quat_inv, gt.quat)
        mujoco.mju_rotVecQuat(self._linvel_body, gt.linvel, self._quat_inv)
        self.pub_odom.publish(self.cdr_odom.encode(sec, nsec, gt.pos, gt.quat, self._linvel_body, gt.angvel))
        self.tf.maybe_publish(k, gt.pos, gt.quat, sim.data.qpos)
        forces = sim.foot_contact_forces()
        in_contact = forces[:, 2] > CONTACT_FORCE_N
        self.pub_contact.publish(self.cdr_contact.encode(sec, nsec, k, forces, in_contact))

    def _age_values(self) -> dict[str, Any]:
        a = self.cmd_age.summary()
        return {"command_age_p50_ticks": a.p50, "command_age_p99_ticks": a.p99,
                "command_age_max_ticks": a.max, "command_age_within_2_ticks": a.within_2,
                "command_age_steps": a.steps}

    def _publish_diagnostics(self) -> None:
        self.diag.publish(self.sim.tick)

    def _pace(self) -> str:
        """The sim's own real-time factor: sim s stepped per wall s since its first step ("" before the
        second); unlike a run's (biped_bringup.report), without the start-up and the recorder's drain."""
        if self.first_step_wall is None or self.sim.tick < 2:
            return ""
        wall = time.monotonic() - self.first_step_wall
        return f"{(self.sim.tick - 1) * DT / wall:.4f}" if wall > 0 else ""

    def _status(self) -> Status:
        c = self.sim.counters
        values = {
            "tick": self.sim.tick,
            "sim_time_s": round(self.sim.t, 6),
            "sync": self.sync,
            "timeouts": self.gate.timeouts,
            "refused_commands": c.refused_commands,
            "stale_commands": self.gate.stale,
            "repeated_commands": self.gate.repeated,
            "torque_saturations": c.saturated,
            "speed_violations": c.speed_violations,
            "real_time_factor": self._pace(),
            "late_ticks": self.pacer.late_ticks,
            "slipped_ticks": self.pacer.slipped_ticks,
            "stale_steps": self.stale_steps,
            **self._age_values(),
            "fell": self.sim.fallen,
            "fall_tick": c.fall_tick,
            **self.refusals.values(),
        }
        refused = self.refusals.total  # every refused /joint_command (and non-finite state held back)
        level, message = level_of({"fell": self.sim.fallen, "diverged": self.diverged,
                                   "lockstep timeouts": self.gate.timeouts > 0,
                                   "commands refused": refused >= REFUSALS_ERROR},
                                  {"commands refused": refused > 0})
        return level, message, values

    def close(self) -> None:
        if self.recorder is not None:
            self.recorder.close()
            self.recorder = None


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        try:
            node = SimNode()
        except (ValueError, OSError) as e:
            print(f"sim_node: bad parameter: {e}", file=sys.stderr)
            code = 2
        else:
            spin(node, self_taken=node.self_taken)  # lean loop (biped_ros.spin); BIPED_SPIN=rclpy: rclpy.spin
    except SimStop as s:
        code = s.code
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            # a stop signal while the video is being finalised would leave an MP4 without its index
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
            node.close()
            if code in (0, 1):
                time.sleep(0.2)  # let the last events/diagnostics leave before the publishers go
            node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)


if __name__ == "__main__":
    main()
