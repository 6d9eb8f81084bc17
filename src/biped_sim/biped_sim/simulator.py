"""MuJoCo simulation of the biped with a 1 ms step: the pure core behind ``sim_node``.

No rclpy, no message packages, no wall clock: the caller drives time by calling ``step()``; tick k is
simulated time t = k * 1 ms (docs/DESIGN.md).

What it does each step (k -> k + 1):
  1. validate the torque command (10 finite values, model order, or names that are a permutation of the
     model's joints); a refused command is counted and the last valid command applies (zero before any);
  2. saturate at +-TORQUE_LIMIT (33.5 N m), counting saturated (tick, joint) pairs;
  3. apply the scripted pushes active at t as ``xfrc_applied`` on the trunk (world-frame force at its CoM);
  4. ``mj_step`` (as ``mj_step2`` after the position and velocity stages, which the previous tick's
     ``mj_forward`` computed, unless the state was changed since; then ``mj_forward``, so sensors are those
     of the new state) with MuJoCo's
     auto-reset disabled; any new MuJoCo warning or a NaN/inf in qpos/qvel/qacc
     raises ``SimulationDiverged`` (MuJoCo would otherwise reset the state silently);
  5. count joint speed violations (|qdot| > SPEED_LIMIT = 21 rad/s, per (tick, joint) pair) and detect a fall
     (trunk height < fall_height or tilt > fall_tilt_deg), queuing events for the caller.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, cast

import mujoco
import numpy as np
import numpy.typing as npt
from biped_core.arrays import BoolArray, FloatArray, IntArray, all_finite

from biped_sim import robot_model
from biped_sim.robot_model import SPEED_LIMIT, TORQUE_LIMIT, RobotModel
from biped_sim.terrain import FLAT, TerrainConfig

DT: float = 0.001  # s, physics step (one tick)
DEFAULT_FALL_HEIGHT: float = 0.25  # m, trunk CoM height below which the robot has fallen (standing: 0.5 m)
DEFAULT_FALL_TILT_DEG: float = 60.0  # deg, angle between the trunk z axis and the world z axis
CONTACT_FORCE_N: float = 1.0  # N, normal force above which a foot counts as touching (foot_contact_forces)


class SimulatorError(RuntimeError):
    """Base of the simulator's errors."""


class SimulationDiverged(SimulatorError):
    """MuJoCo raised a warning (bad qacc/qpos/qvel, contact buffer full...) or the state is not finite."""


class CommandStatus(enum.IntEnum):
    """Outcome of the torque command of one ``step()``."""

    OK = 0
    REFUSED_NONFINITE = 1  # NaN or inf in the torques
    REFUSED_LENGTH = 2  # not one torque per joint
    REFUSED_NAMES = 3  # names unknown, repeated, or not one per joint


@dataclass(frozen=True)
class Push:
    """A scripted external push: world-frame force (N) at the trunk CoM for t in [t, t + duration) s."""

    t: float  # s, sim time of the start
    force: tuple[float, float, float]  # N, world frame
    duration: float  # s

    def __post_init__(self) -> None:
        if not (math.isfinite(self.t) and self.t >= 0.0):
            raise ValueError(f"push field 't' = {self.t!r}: must be a finite time >= 0 s")
        if not (math.isfinite(self.duration) and self.duration > 0.0):
            raise ValueError(f"push field 'duration' = {self.duration!r}: must be a finite time > 0 s")
        if len(self.force) != 3 or not all(math.isfinite(f) for f in self.force):
            raise ValueError(f"push field 'force' = {self.force!r}: must be 3 finite values (N, world frame)")
        if max(abs(f) for f in self.force) > 1e4:
            raise ValueError(f"push field 'force' = {self.force!r}: each component must be in [-1e4, 1e4] N")


JointPermutation = IntArray | None | Literal[False]
"""Model index of each named joint (None: the names are the model order; False: not a permutation of it)."""


_sum = np.add.reduce  # ndarray.sum without its Python wrapper (the same reduction)


def _as_slice(index: IntArray) -> slice | IntArray:
    """The slice selecting what `index` (n,) selects when its entries are consecutive, else `index`."""
    start = int(index[0])
    if np.array_equal(index, np.arange(start, start + len(index))):
        return slice(start, start + len(index))
    return index


def pushes_from_list(items: Sequence[Any]) -> tuple[Push, ...]:
    """Parse pushes from YAML/JSON: a list of ``{t, force: [fx, fy, fz], duration}``
    or ``[t, [fx, fy, fz], duration]`` (s, N world frame, s)."""
    out = []
    for i, it in enumerate(items or ()):
        if isinstance(it, dict):
            unknown = sorted(set(it) - {"t", "force", "duration"})
            if unknown:
                raise ValueError(
                    f"pushes[{i}]: unknown key(s) {unknown}; allowed keys: ['duration', 'force', 't']"
                )
            try:
                t, force, dur = it["t"], it["force"], it["duration"]
            except KeyError as e:
                raise ValueError(f"pushes[{i}]: missing field {e.args[0]!r}") from None
        elif isinstance(it, (list, tuple)) and len(it) == 3:
            t, force, dur = it
        else:
            raise ValueError(
                f"pushes[{i}] = {it!r}: expected {{t, force, duration}} or [t, [fx, fy, fz], duration]"
            )
        try:
            # the length is checked by Push.__post_init__ (ValueError), hence the cast
            force3 = cast(tuple[float, float, float], tuple(float(f) for f in force))
            out.append(Push(t=float(t), force=force3, duration=float(dur)))
        except (TypeError, ValueError) as e:
            raise ValueError(f"pushes[{i}]: {e}") from None
    return tuple(out)


@dataclass(frozen=True)
class ImuNoise:
    """Standard deviations of the zero-mean Gaussian noise added to the IMU (0 = none)."""

    orientation: float = 0.0  # rad, of a random small rotation applied to the measured orientation
    gyro: float = 0.0  # rad/s
    accel: float = 0.0  # m/s^2

    def __post_init__(self) -> None:
        for name in ("orientation", "gyro", "accel"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.0 <= v <= 10.0):
                raise ValueError(f"imu noise field {name!r} = {v!r}: allowed range [0, 10]")


@dataclass(frozen=True)
class SimConfig:
    """Simulator configuration.

    terrain: floor + stairs; seed: of the IMU noise generator; imu_noise: standard deviations;
    fall_height (m) and fall_tilt_deg (deg): fall thresholds; pushes: scripted pushes on the trunk;
    hold_last_valid: a refused command applies the last valid one (True) or zero torque (False);
    foot_switches: the robot has a contact switch under each foot (SimState.foot_switch).
    """

    terrain: TerrainConfig = FLAT
    seed: int = 0
    imu_noise: ImuNoise = field(default_factory=ImuNoise)
    fall_height: float = DEFAULT_FALL_HEIGHT  # m
    fall_tilt_deg: float = DEFAULT_FALL_TILT_DEG  # deg
    pushes: tuple[Push, ...] = ()
    hold_last_valid: bool = True
    foot_switches: bool = True

    def __post_init__(self) -> None:
        if not (math.isfinite(self.fall_height) and 0.0 <= self.fall_height <= 1.0):
            raise ValueError(f"fall_height = {self.fall_height!r}: allowed range [0, 1] m")
        if not (math.isfinite(self.fall_tilt_deg) and 0.0 < self.fall_tilt_deg <= 180.0):
            raise ValueError(f"fall_tilt_deg = {self.fall_tilt_deg!r}: allowed range (0, 180] deg")
        if self.seed < 0:
            raise ValueError(f"seed = {self.seed!r}: must be >= 0")


@dataclass
class SimState:
    """What the robot's sensors report at one tick (model joint order).

    q (10,) rad, dq (10,) rad/s, tau (10,) N m: torque applied during the step that led here (saturated);
    quat (4,) w, x, y, z: trunk orientation in the world; gyro (3,) rad/s, body frame;
    accel (3,) m/s^2, body frame, specific force (reads +9.81 on z at rest);
    foot_switch (2,) bool [left, right]: the feet's contact switches, pressed while the ground's normal force
    on the foot exceeds CONTACT_FORCE_N (None without switches: SimConfig.foot_switches False).
    """

    tick: int
    t: float
    q: FloatArray
    dq: FloatArray
    tau: FloatArray
    quat: FloatArray
    gyro: FloatArray
    accel: FloatArray
    foot_switch: BoolArray | None = None


@dataclass
class GroundTruth:
    """Trunk pose and twist: pos (3,) m world, quat (4,) w, x, y, z, linvel (3,) m/s world,
    angvel (3,) rad/s body frame."""

    tick: int
    t: float
    pos: FloatArray
    quat: FloatArray
    linvel: FloatArray
    angvel: FloatArray


@dataclass
class SimCounters:
    """Running counts, reported in diagnostics."""

    refused_commands: int = 0
    saturated: int = 0  # (tick, joint) pairs whose command exceeded +-TORQUE_LIMIT
    speed_violations: int = 0  # (tick, joint) pairs with |qdot| > SPEED_LIMIT
    fall_tick: int = -1  # first tick at which a fall was detected, -1 = never


class Simulator:
    """The biped in MuJoCo, stepped one 1 ms tick at a time."""

    def __init__(self, config: SimConfig | None = None) -> None:
        self.config = config or SimConfig()
        self.model, self.data, self.robot = robot_model.load(self.config.terrain)
        self._foot_geoms = tuple(mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot")
                                 for leg in ("left", "right"))
        if abs(self.model.opt.timestep - DT) > 1e-12:
            raise SimulatorError(f"model timestep {self.model.opt.timestep} s != {DT} s")
        # MuJoCo resets the state silently on bad accelerations unless told not to.
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        self.robot_model: RobotModel = self.robot
        self.n: int = self.robot.n_joints
        self.joint_names: tuple[str, ...] = self.robot.joint_names
        self._name_perm_cache: dict[tuple[str, ...], JointPermutation] = {self.joint_names: None}
        self._rng = np.random.default_rng(self.config.seed)
        self._pushes = tuple(sorted(self.config.pushes, key=lambda p: p.t))
        self._push_started = [False] * len(self._pushes)
        self._cos_tilt_limit = math.cos(math.radians(self.config.fall_tilt_deg))
        # views of the MjData arrays read every tick (a property read builds a new array object each time),
        # and the index arrays that are consecutive as slices (a slice's copy is cheaper than a gather)
        d, r = self.data, self.robot
        self._qpos, self._qvel, self._qacc, self._ctrl = d.qpos, d.qvel, d.qacc, d.ctrl
        self._sensordata, self._warning_number = d.sensordata, d.warning.number
        self._qpos_at, self._qvel_at, self._ctrl_at = (_as_slice(r.qpos_idx), _as_slice(r.qvel_idx),
                                                       _as_slice(r.actuator_idx))
        self._imu = tuple(slice(r.sensors[n].adr, r.sensors[n].adr + r.sensors[n].dim)
                          for n in ("imu_quat", "imu_gyro", "imu_acc"))
        if r.root_quat.start != r.root_pos.stop:
            raise SimulatorError("the free joint's quaternion does not follow its position in qpos")
        self._root_pose = slice(r.root_pos.start, r.root_quat.stop)  # x, y, z, qw, qx, qy, qz
        self.reset()

    # ------------------------------------------------------------------ lifecycle
    def reset(self) -> None:
        """Back to tick 0 in the ``home`` keyframe, counters and events cleared, noise generator re-seeded."""
        self.robot.reset_home(self.data)
        self._forwarded = self.data.qpos.tobytes() + self.data.qvel.tobytes()  # the state mj_forward ran on
        self.tick: int = 0
        self.counters = SimCounters()
        self.fallen: bool = False
        self.events: list[dict[str, Any]] = []
        self._last_valid = np.zeros(self.n)
        self._applied = np.zeros(self.n)
        self._cmd = np.zeros(self.n)
        self._rng = np.random.default_rng(self.config.seed)
        self._push_started = [False] * len(self._pushes)
        self._warn_counts = self._warning_counts()
        self._warn_bytes = self._warn_counts.tobytes()  # the fast path's comparison (np.array_equal: 2 us)

    @property
    def last_valid(self) -> FloatArray:
        """(10,) N m, the last accepted command (zero before any), model order, before saturation."""
        return self._last_valid

    @property
    def t(self) -> float:
        """s, simulated time of the current tick."""
        return self.tick * DT

    # ------------------------------------------------------------------ commands
    def check_command(
        self, torques: Any, names: Sequence[str] | None = None
    ) -> tuple[CommandStatus, FloatArray | None]:
        """Validate a command; return (status, torques in model order) -- torques is None when refused."""
        if names is not None:
            key = tuple(names)
            if key in self._name_perm_cache:
                perm = self._name_perm_cache[key]
            else:
                perm = self._permutation(key)
                if len(self._name_perm_cache) < 64:
                    self._name_perm_cache[key] = perm
            if perm is False:
                return CommandStatus.REFUSED_NAMES, None
        else:
            perm = None
        try:
            tau = np.asarray(torques, dtype=float)
        except (TypeError, ValueError):
            return CommandStatus.REFUSED_NONFINITE, None
        if tau.shape != (self.n,):
            return CommandStatus.REFUSED_LENGTH, None
        if not all_finite(tau):
            return CommandStatus.REFUSED_NONFINITE, None
        if perm is not None:
            ordered = np.empty(self.n)
            ordered[perm] = tau  # tau[i] is for joint names[i] = model joint perm[i]
            tau = ordered
        return CommandStatus.OK, tau

    def _permutation(self, names: tuple[str, ...]) -> IntArray | Literal[False]:
        idx = self.robot.joint_index
        if len(names) != self.n or len(set(names)) != self.n or any(n not in idx for n in names):
            return False
        return np.array([idx[n] for n in names], dtype=int)

    # ------------------------------------------------------------------ stepping
    def step(self, torques: Any, names: Sequence[str] | None = None) -> CommandStatus:
        """Advance one tick (k -> k + 1) with joint torques (10,) N m, model order (or in ``names``' order).

        A refused command (see ``CommandStatus``) is counted and the last valid command (or zero, per
        config) applies instead; the simulation always advances. Raises SimulationDiverged.
        """
        status, tau = self.check_command(torques, names)
        if tau is None:
            self.counters.refused_commands += 1
            tau = self._last_valid if self.config.hold_last_valid else np.zeros(self.n)
        else:
            self._last_valid = tau
        np.minimum(np.maximum(tau, -TORQUE_LIMIT), TORQUE_LIMIT, out=self._cmd)  # np.clip's operations
        if self._cmd.tobytes() != tau.tobytes():  # (finite: the clamp changed a command beyond the limit)
            self.counters.saturated += int((np.abs(tau) > TORQUE_LIMIT).sum())
        d = self.data
        self._ctrl[self._ctrl_at] = self._cmd
        self._apply_pushes()

        if self._qpos.tobytes() + self._qvel.tobytes() == self._forwarded:
            # mj_step would first recompute the position and velocity stages of this state, which the
            # mj_forward below (or reset's) computed: its checks, then mj_step2 (actuation, acceleration,
            # constraint force, integration) are mj_step from there, the same bits, one forward pass cheaper
            mujoco.mj_checkPos(self.model, d)
            mujoco.mj_checkVel(self.model, d)
            mujoco.mj_step2(self.model, d)
        else:  # the state was changed from outside since (a test, a tool): the whole step
            mujoco.mj_step(self.model, d)
        # integration leaves sensordata/site_xpos at the state *before* it: recompute them (and the
        # accelerations under the torque just applied) at the new state, so tick k's readings are of tick k.
        mujoco.mj_forward(self.model, d)
        self._forwarded = self._qpos.tobytes() + self._qvel.tobytes()
        self.tick += 1
        self._applied[:] = self._cmd
        self._check_divergence()

        dq = self._qvel[self._qvel_at].tolist()  # (finite: _check_divergence)
        if max(dq) > SPEED_LIMIT or min(dq) < -SPEED_LIMIT:
            self.counters.speed_violations += sum(abs(v) > SPEED_LIMIT for v in dq)
        if not self.fallen and self._is_fallen():
            self.fallen = True
            self.counters.fall_tick = self.tick
            z = float(d.qpos[self.robot.root_pos][2])
            self.events.append(
                {"event": "fall", "t": self.t, "tick": self.tick, "height": z, "tilt_deg": self.tilt_deg()}
            )
        return status

    def _apply_pushes(self) -> None:
        if not self._pushes:
            return
        t = self.t
        f = np.zeros(3)
        for i, p in enumerate(self._pushes):
            if p.t <= t + 1e-9 and t < p.t + p.duration - 1e-9:
                f += p.force
                if not self._push_started[i]:
                    self._push_started[i] = True
                    self.events.append(
                        {
                            "event": "push",
                            "t": t,
                            "tick": self.tick,
                            "force": list(p.force),
                            "duration": p.duration,
                        }
                    )
        self.data.xfrc_applied[self.robot.trunk_id, :3] = f
        self.data.xfrc_applied[self.robot.trunk_id, 3:] = 0.0

    def _warning_counts(self) -> npt.NDArray[np.int32]:
        counts: npt.NDArray[np.int32] = self.data.warning.number.copy()  # (mjNWARNING,); one read, ~1 us
        return counts

    def _check_divergence(self) -> None:
        d = self.data
        counts = self._warning_number
        if counts.tobytes() == self._warn_bytes and math.isfinite(
            float(_sum(self._qpos)) + float(_sum(self._qvel)) + float(_sum(self._qacc))
        ):
            return  # fast path: no new warning, all finite (a sum is non-finite iff some element is)
        new = [mujoco.mjtWarning(i).name for i in np.flatnonzero(counts > self._warn_counts)]
        self._warn_counts = counts.copy()
        self._warn_bytes = self._warn_counts.tobytes()
        bad = [
            n for n, a in (("qpos", d.qpos), ("qvel", d.qvel), ("qacc", d.qacc)) if not np.all(np.isfinite(a))
        ]
        if new or bad:
            msg = f"simulation diverged at tick {self.tick} (t = {self.t:.3f} s):"
            if new:
                msg += f" MuJoCo warning(s) {new}"
            if bad:
                msg += f" non-finite {bad}"
            self.events.append({"event": "divergence", "t": self.t, "tick": self.tick, "reason": msg})
            raise SimulationDiverged(msg)

    # ------------------------------------------------------------------ fall
    def tilt_deg(self) -> float:
        """deg, angle between the trunk z axis and the world z axis."""
        _w, x, y, _z = self.data.qpos[self.robot.root_quat]
        c = 1.0 - 2.0 * (x * x + y * y)  # R[2, 2]
        return math.degrees(math.acos(max(-1.0, min(1.0, c))))

    def _is_fallen(self) -> bool:
        _px, _py, z, _w, x, y, _z = self._qpos[self._root_pose].tolist()  # Python floats: the same doubles
        if z < self.config.fall_height:
            return True
        tilt_cos: float = 1.0 - 2.0 * (x * x + y * y)
        return tilt_cos < self._cos_tilt_limit

    # ------------------------------------------------------------------ outputs
    def pop_events(self) -> list[dict[str, Any]]:
        """Events since the last call: {"event": "fall"|"push"|"divergence", "t": s, "tick": k, ...}."""
        ev, self.events = self.events, []
        return ev

    def state(self) -> SimState:
        """Sensor readings at the current tick (fresh arrays; IMU noise drawn from the seeded generator)."""
        sensors, (at_quat, at_gyro, at_acc) = self._sensordata, self._imu
        quat, gyro, accel = sensors[at_quat].copy(), sensors[at_gyro].copy(), sensors[at_acc].copy()
        noise = self.config.imu_noise
        if noise.gyro > 0.0:
            gyro += self._rng.normal(0.0, noise.gyro, 3)
        if noise.accel > 0.0:
            accel += self._rng.normal(0.0, noise.accel, 3)
        if noise.orientation > 0.0:
            dq = np.array([1.0, 0.0, 0.0, 0.0])
            rv = self._rng.normal(0.0, noise.orientation, 3)
            mujoco.mju_quatIntegrate(dq, rv, 1.0)
            out = np.empty(4)
            mujoco.mju_mulQuat(out, quat, dq)
            quat = out
        return SimState(
            tick=self.tick,
            t=self.t,
            q=self._qpos[self._qpos_at].copy(),
            dq=self._qvel[self._qvel_at].copy(),
            tau=self._applied.copy(),
            quat=quat,
            gyro=gyro,
            accel=accel,
            foot_switch=self.foot_switches() if self.config.foot_switches else None,
        )

    def foot_switches(self) -> BoolArray:
        """(2,) bool [left, right], the feet's contact switches: pressed while the ground's (or a stair's)
        normal force on the foot exceeds CONTACT_FORCE_N (a binary sensor: no force is reported)."""
        return self.foot_contact_forces()[:, 2] > CONTACT_FORCE_N

    def ground_truth(self) -> GroundTruth:
        """Trunk pose and twist at the current tick (evaluation only: no controller may read this)."""
        d, r = self.data, self.robot
        return GroundTruth(
            tick=self.tick,
            t=self.t,
            pos=d.qpos[r.root_pos].copy(),
            quat=d.qpos[r.root_quat].copy(),
            linvel=d.qvel[r.root_linvel].copy(),
            angvel=d.qvel[r.root_angvel].copy(),
        )

    def foot_contact_forces(self) -> FloatArray:
        """(2, 3) N, world frame: the total contact force the ground (or a stair) exerts on each foot geom
        [left, right] at the current tick, from MuJoCo's contact solver (evaluation only, like
        ground_truth()). A foot touches when its normal (z) force exceeds CONTACT_FORCE_N."""
        d, m = self.data, self.model
        if d.ncon == 0:
            return np.zeros((2, 3))
        out = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
        f6 = np.zeros(6)
        contacts = d.contact  # its fields as arrays, read once (d.contact[i] builds a struct: ~5 us each)
        geom1, geom2, frames = contacts.geom1.tolist(), contacts.geom2.tolist(), contacts.frame
        for i, (g1, g2) in enumerate(zip(geom1, geom2, strict=True)):
            for f, gid in enumerate(self._foot_geoms):
                if gid == g1 or gid == g2:
                    mujoco.mj_contactForce(m, d, i, f6)
                    fn, ft1, ft2 = f6[:3].tolist()  # normal, tangential 1, 2 (contact frame)
                    r = frames[i].tolist()  # the frame's rows: normal, tangent 1, tangent 2 (world)
                    sign = 1.0 if gid == g2 else -1.0  # the force acts on geom2 (+) / geom1 (-)
                    acc = out[f]
                    for j in range(3):  # world = frame^T f, in Python floats
                        acc[j] += sign * (fn * r[j] + ft1 * r[3 + j] + ft2 * r[6 + j])
        return np.array(out)

    def site_pos(self, name: str) -> FloatArray:
        """m, world position of a named site (e.g. 'left_foot') at the current tick."""
        pos: FloatArray = self.data.site_xpos[self.robot.site_ids[name]].copy()
        return pos
