"""A second engine for the landing: MuJoCo flies the released box, lands it on the table and the same
judge (:func:`flipopt.sim.judge.judge_track`) scores it.

The MuJoCo world holds only what the landing meets: the table plane at ``table_height`` and a free
box with the :class:`flipopt.box.Box`'s size, mass and inertia (about its centre of mass, which is its
centre for uniform density and :attr:`flipopt.box.Box.com_offset` from it otherwise). The arm is not
in it: the box is handed over in the state PyBullet's
cell measured when the fingers let go (:attr:`flipopt.sim.executor.Execution.release_state`), or in
the plan's ideal release state (:attr:`flipopt.planners.base.FlipPlan.box_state`), and from then on
the two engines fly and land the same box independently. Each parameter of the model and the
measurement that chose it are in ``docs/simulation.md`` ("A second engine: MuJoCo").

World frame as everywhere: z up, the table plane at ``table_height`` [m], gravity 9.81 m/s^2 along -z.
MuJoCo's free joint holds the position of the centre, the orientation as a unit quaternion (w, x, y,
z) of ``R_world_box``, the centre's velocity in world axes and the angular velocity in **box** axes;
:func:`set_box_state` and :func:`box_state` convert from and to :class:`flipopt.physics.BoxState`
(angular velocity in world axes).

``mujoco`` is imported inside the functions that need it, so ``import flipopt.sim.mujoco_landing`` is
cheap.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from flipopt.box import Box
from flipopt.errors import InvalidValueError, MissingExtraError
from flipopt.physics.flight import GRAVITY, BoxState, matrix_from_quaternion, quaternion_from_matrix
from flipopt.sim.judge import Verdict, judge_track
from flipopt.sim.track import REST_SPEED_M_S, REST_SPIN_RAD_S, BoxTrack

INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")
"""MuJoCo's integrators, by their MJCF names."""


@dataclass(frozen=True)
class MujocoConfig:
    """The MuJoCo landing's settings (each justified by a measurement in ``docs/simulation.md``).

    Attributes:
        time_step_s: MuJoCo's step [s]. 0.25 ms: the contact's time constant cannot be shorter than
            two steps (MuJoCo lengthens it silently), and a 0.5 ms time constant is what keeps a
            corner landing at 3-4 m/s near 1 mm deep (0.85 and 1.05 mm).
        integrator: MuJoCo's integrator (:data:`INTEGRATORS`). RK4 flies the box as the physics model
            does (within 1e-5 mm and 1e-3 deg after 0.4 s of spin about all three axes); MuJoCo's
            default semi-implicit Euler is 2 mm and 0.15 deg off over the same flight at 1 ms.
        contact_time_constant_s: ``solref[0]``, the time constant of the contact's critically damped
            reference spring [s]; the stiffness, in effect. MuJoCo's default 0.02 s lets a corner sink
            20 mm at 3 m/s and stands almost any landing.
        contact_damping_ratio: ``solref[1]`` [-]. 2 (overdamped), so that the contact returns 4 % of
            a 3 m/s flat impact rather than 11 % (at 1), and a box landing on a corner at 4 m/s lifts
            off the table by 1.7 mm rather than 20 mm: the box's restitution is 0.
        settle_s: how long after the planned release the box is judged, as PyBullet's executor does
            (:attr:`flipopt.sim.executor.ExecutionConfig.settle_s`) [s].
        rest_stop_s: once the box has touched the table and been at rest (the judge's thresholds) this
            long without a break, the landing stops early [s].
        record_dt_s: how often the track is recorded for the judge [s] (as PyBullet's executor: 2 ms).
    """

    time_step_s: float = 2.5e-4
    integrator: str = "RK4"
    contact_time_constant_s: float = 5e-4
    contact_damping_ratio: float = 2.0
    settle_s: float = 4.0
    rest_stop_s: float = 0.3
    record_dt_s: float = 0.002

    def __post_init__(self) -> None:
        if not 0 < self.time_step_s <= 0.01:
            raise InvalidValueError(f"MujocoConfig.time_step_s must lie in (0, 0.01] s, got {self.time_step_s!r}")
        if self.integrator not in INTEGRATORS:
            raise InvalidValueError(f"MujocoConfig.integrator must be one of {', '.join(INTEGRATORS)}, "
                                    f"got {self.integrator!r}")
        if not self.contact_time_constant_s >= 2 * self.time_step_s:
            raise InvalidValueError(
                f"MujocoConfig.contact_time_constant_s must be at least two time steps "
                f"({2 * self.time_step_s:.3g} s), got {self.contact_time_constant_s!r}: MuJoCo would lengthen it "
                "to that silently; shorten time_step_s for a stiffer contact")
        if not 0 < self.contact_damping_ratio <= 10:
            raise InvalidValueError(f"MujocoConfig.contact_damping_ratio must lie in (0, 10], "
                                    f"got {self.contact_damping_ratio!r}")
        for name in ("settle_s", "rest_stop_s", "record_dt_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidValueError(f"MujocoConfig.{name} must be a positive time [s], got {value!r}")
        if self.record_dt_s < self.time_step_s:
            raise InvalidValueError(f"MujocoConfig.record_dt_s ({self.record_dt_s!r} s) must be at least one time "
                                    f"step ({self.time_step_s!r} s)")


def mjcf(box: Box, table_height: float = 0.0, table_friction: float = 0.6,
         config: MujocoConfig = MujocoConfig()) -> str:
    """The MJCF text of the landing's world: the table plane and the free box.

    Args:
        box: the box or cylinder (size, shape, mass, friction; inertia from :attr:`flipopt.box.Box.inertia`).
        table_height: the table plane's height [m].
        table_friction: the table's Coulomb coefficient [-] (:attr:`flipopt.sim.scene.SimConfig.table_friction`).
        config: the MuJoCo settings.

    The box-table contact is an explicit ``<pair>`` with the friction PyBullet uses, the product of
    the two coefficients (MuJoCo would take the larger), sliding friction only (``condim`` 3: PyBullet's
    rolling and spinning friction are 0), the configured ``solref`` and MuJoCo's default ``solimp``.
    """
    if not 0 < table_friction <= 2:
        raise InvalidValueError(f"table_friction must lie in (0, 2], got {table_friction!r}")
    hx, hy, hz = (float(v) for v in box.half_extents)
    inertia = box.inertia
    if box.has_com_offset:  # about the centre of mass, box axes: MuJoCo's order xx yy zz xy xz yz
        values = " ".join(repr(float(inertia[i, j])) for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)))
        com = " ".join(repr(float(v)) for v in box.com)
        inertial = f'<inertial pos="{com}" mass="{box.mass!r}" fullinertia="{values}"/>'
    else:
        ix, iy, iz = (float(v) for v in np.diag(inertia))
        inertial = f'<inertial pos="0 0 0" mass="{box.mass!r}" diaginertia="{ix!r} {iy!r} {iz!r}"/>'
    mu = box.friction * table_friction
    if box.is_cylinder:  # MuJoCo's cylinder stands along its z: turn it onto the box frame's x axis
        half_turn = math.sqrt(0.5)
        geom = f'<geom name="box" type="cylinder" size="{hy!r} {hx!r}" quat="{half_turn!r} 0 {half_turn!r} 0"/>'
    else:
        geom = f'<geom name="box" type="box" size="{hx!r} {hy!r} {hz!r}"/>'
    return f"""<mujoco model="flipopt-landing">
  <option timestep="{config.time_step_s!r}" integrator="{config.integrator}" gravity="0 0 {-GRAVITY!r}"/>
  <worldbody>
    <geom name="table" type="plane" size="0 0 1" pos="0 0 {float(table_height)!r}"/>
    <body name="box">
      <freejoint name="box"/>
      {inertial}
      {geom}
    </body>
  </worldbody>
  <contact>
    <pair geom1="box" geom2="table" condim="3" friction="{mu!r} {mu!r} 0 0 0"
          solref="{config.contact_time_constant_s!r} {config.contact_damping_ratio!r}"/>
  </contact>
</mujoco>
"""


@functools.lru_cache(maxsize=8)
def build_model(box: Box, table_height: float = 0.0, table_friction: float = 0.6,
                config: MujocoConfig = MujocoConfig()) -> Any:  # mujoco.MjModel (the bindings ship no stubs)
    """The compiled ``mujoco.MjModel`` of :func:`mjcf` (kept for the last few boxes and settings).

    Raises:
        MissingExtraError: ``mujoco`` is not installed.
    """
    mujoco = import_mujoco()
    return mujoco.MjModel.from_xml_string(mjcf(box, table_height, table_friction, config))


def import_mujoco() -> Any:
    """The ``mujoco`` module (a dependency of flipopt; a broken install says how to repair it)."""
    try:
        import mujoco
    except ImportError as exc:
        raise MissingExtraError(f"the MuJoCo landing needs the mujoco package ({exc}); reinstall flipopt: "
                                "pip install -e .") from exc
    return mujoco


def set_box_state(model: Any, data: Any, state: BoxState) -> None:
    """Put the box of ``model`` in ``state`` (world frame) in ``data``, time 0, and compute the
    derived quantities (contacts included)."""
    mujoco = import_mujoco()
    mujoco.mj_resetData(model, data)
    data.qpos[:3] = state.position
    data.qpos[3:7] = quaternion_from_matrix(state.R_world_box)
    data.qvel[:3] = state.velocity
    data.qvel[3:6] = state.omega_body
    mujoco.mj_forward(model, data)


def box_state(data: Any) -> BoxState:
    """The box's :class:`flipopt.physics.BoxState` in ``data`` (world frame)."""
    R = matrix_from_quaternion(data.qpos[3:7])
    return BoxState(np.array(data.qpos[:3]), R, np.array(data.qvel[:3]), R @ np.array(data.qvel[3:6]))


def penetration(data: Any) -> float:
    """How far the box is inside the table now [m] (0 when it does not touch it)."""
    if data.ncon == 0:
        return 0.0
    return max(0.0, -float(np.min(data.contact.dist[: data.ncon])))


def land(box: Box, state: BoxState, *, table_height: float = 0.0, table_friction: float = 0.6,
         config: MujocoConfig = MujocoConfig(), start_time_s: float = 0.0,
         release_time_s: float | None = None) -> BoxTrack:
    """Fly ``box`` from ``state`` and land it on the table in MuJoCo; the track the judge reads.

    Args:
        state: the box at hand-over (world frame), at trajectory time ``start_time_s`` [s].
        release_time_s: the planned release instant [s] (default ``start_time_s``); the box is
            judged ``config.settle_s`` after it, as in PyBullet's cell, or earlier once it has rested
            ``config.rest_stop_s`` on the table.

    Returns:
        A :class:`flipopt.sim.track.BoxTrack` sampled every ``config.record_dt_s`` from the
        hand-over (times in trajectory time [s]); ``touching_robot`` is all False (no arm here).
    """
    mujoco = import_mujoco()
    model = build_model(box, float(table_height), float(table_friction), config)
    data = mujoco.MjData(model)
    set_box_state(model, data, state)
    dt = config.time_step_s
    release = start_time_s if release_time_s is None else release_time_s
    n_steps = max(1, math.ceil((release + config.settle_s - start_time_s) / dt - 1e-9))
    record_every = max(1, round(config.record_dt_s / dt))
    times, states, on_table = [], [], []
    landed, rest_since = False, None
    for k in range(1, n_steps + 1):
        mujoco.mj_step(model, data)
        if data.ncon > 0:
            landed = True
        if k % record_every and k != n_steps:
            continue
        t = start_time_s + k * dt
        s = box_state(data)
        if not (np.all(np.isfinite(s.position)) and np.all(np.isfinite(s.velocity))):
            raise InvalidValueError(f"MuJoCo's box diverged at t = {t:.4f} s: shorten MujocoConfig.time_step_s")
        times.append(t)
        states.append(s)
        on_table.append(data.ncon > 0)
        resting = (landed and np.linalg.norm(s.velocity) < REST_SPEED_M_S
                   and np.linalg.norm(s.omega_world) < REST_SPIN_RAD_S)
        rest_since = (rest_since if rest_since is not None else t) if resting else None
        if rest_since is not None and t - rest_since >= config.rest_stop_s:
            break
    on = np.array(on_table, dtype=bool)
    return BoxTrack(np.array(times), tuple(states), on, np.zeros_like(on))


def judge_landing(box: Box, state: BoxState, *, window_top_deg: float | None = None, table_height: float = 0.0,
                  table_friction: float = 0.6, config: MujocoConfig = MujocoConfig(), start_time_s: float = 0.0,
                  release_time_s: float | None = None) -> Verdict:
    """MuJoCo's landing of ``box`` from ``state`` (:func:`land`), judged by the cell's judge
    (:func:`flipopt.sim.judge.judge_track`; ``window_top_deg`` [deg] for its "tipped" flag)."""
    track = land(box, state, table_height=table_height, table_friction=table_friction, config=config,
                 start_time_s=start_time_s, release_time_s=release_time_s)
    return judge_track(box, track, window_top_deg)
