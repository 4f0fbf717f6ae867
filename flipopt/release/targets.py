"""The release for a request: the programme's best release for the box, flip, grasp frame and margins
(cached in the process and on disk, :mod:`flipopt.release.store`), turned about the base axis towards
the box; a flip no release lands is refused with the envelope's figures
(:func:`flipopt.release.envelope.explain_infeasible`); :func:`flip_verdict` says whether a named or
explicit flip lands within the limits.

Imports run one way: condition <- brake <- programme <- envelope, store <- targets.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from flipopt.errors import InfeasibleFlipError
from flipopt.release.envelope import explain_infeasible, flip_rotation, largest_rotation, transform_key
from flipopt.release import store
from flipopt.release.programme import POSITION_MARGIN_RAD, ReleaseProgramme, ReleaseTarget

if TYPE_CHECKING:
    from flipopt.robot.model import RobotModel


_ROBOTS: dict[str, RobotModel] = {}
"""One robot model per description (the cache is shared by every planner's own RobotModel)."""


def _robot_key(robot) -> str:
    key = str(robot.description.urdf_path)
    _ROBOTS.setdefault(key, robot)
    return key


@functools.lru_cache(maxsize=32)
def _cached_target(robot_key, box, turn, aim, T_key, spin_axis, table_height, velocity_margin, acceleration_margin):
    from flipopt.physics import FlipSpec

    robot = _ROBOTS[robot_key]
    key = store.entry_key(robot, box, turn, aim, T_key, spin_axis, table_height, velocity_margin, acceleration_margin)
    stored = store.load(key)
    if stored is not None:
        return stored
    target = _solve_target(robot, box, FlipSpec(turn, aim), T_key, spin_axis, table_height, velocity_margin,
                           acceleration_margin)
    store.save(key, target)
    return target


def _solve_target(robot, box, spec, T_key, spin_axis, table_height, velocity_margin, acceleration_margin):
    programme = ReleaseProgramme(robot, box, spec, np.array(T_key), spin_axis, table_height=table_height,
                                 velocity_margin=velocity_margin, acceleration_margin=acceleration_margin)
    try:
        return programme.solve()
    except InfeasibleFlipError:
        pass
    # near the edge of the envelope random starts miss: start from the release of the largest rotation
    try:
        limit = largest_rotation(robot, box, np.array(T_key), spin_axis, table_height=table_height,
                                 velocity_margin=velocity_margin, acceleration_margin=acceleration_margin)
        return programme.solve_from(limit.target)
    except InfeasibleFlipError as exc:
        raise explain_infeasible(robot, box, spec, np.array(T_key), spin_axis, table_height, velocity_margin,
                                 acceleration_margin) from exc


def release_for_flip(robot, box, spec, T_link7_box, spin_axis: int, *, table_height: float = 0.0,
                     velocity_margin: float = 0.9, acceleration_margin: float = 0.9) -> ReleaseTarget:
    """The best release that lands ``spec`` on either end (cached per box, flip, grasp frame and margins).

    Raises:
        InfeasibleFlipError: no release within the limits lands it; the message gives the largest
            rotation within the limits and the binding limits.
    """
    return _cached_target(_robot_key(robot), box, spec.turn, spec.aim, transform_key(T_link7_box), spin_axis,
                          table_height, velocity_margin, acceleration_margin)


def find_release_target(robot, grasp, request, q_pick: np.ndarray) -> ReleaseTarget:
    """The release for ``request`` (:func:`release_for_flip`), turned about the base axis so that joint 1
    stays as close as its limits allow to its value at the pick."""
    target = release_for_flip(robot, request.box, request.flip, grasp.T_link7_box, grasp.grip_axis,
                              table_height=request.table_height, velocity_margin=request.velocity_margin,
                              acceleration_margin=request.acceleration_margin)
    lo, hi = robot.limits.lower[0] + POSITION_MARGIN_RAD, robot.limits.upper[0] - POSITION_MARGIN_RAD
    # joint 1's excursion from the release: back along the release window and the run-up, and over the brake
    qd_in = target.qd if target.window is None else target.window.start[1]
    q_in = target.q if target.window is None else target.window.start[0]
    below, above = q_in[0] - target.q[0] - 0.5 * target.run_up_time * qd_in[0], 0.0
    below, above = min(below, 0.0), max(below, 0.0)
    if target.brake is not None:
        q_brake = target.brake.state(np.linspace(0.0, target.brake.total_s, 60))[0][:, 0] - target.q[0]
        below, above = min(below, float(q_brake.min())), max(above, float(q_brake.max()))
    q1 = float(np.clip(q_pick[0], lo - below, hi - above))
    return target.turned(q1 - target.q[0])


@dataclass(frozen=True)
class FlipVerdict:
    """Whether a flip lands within the limits.

    Attributes:
        turn: the flip asked for (name or rotation to upright [rad]).
        rotation: its nominal in-air rotation, release to the aimed contact [rad] (``turn - aim``).
        least_rotation: the least in-air rotation that lands it, with the release turned by the
            programme's release-angle band towards upright [rad].
        feasible: a release within the limits lands it (the release programme solved).
        target: that release, or None.
    """

    turn: object
    rotation: float
    least_rotation: float
    feasible: bool
    target: ReleaseTarget | None

    def as_dict(self) -> dict:
        out = {"rotation_rad": self.rotation, "least_rotation_rad": self.least_rotation, "feasible": self.feasible}
        if self.target is not None:
            t = self.target
            out.update(spin_rad_s=t.spin, flight_s=t.flight_time, impact_speed_m_s=t.impact_speed,
                       solved_rotation_rad=t.rotation, landing_end=t.end)
        return out


def flip_verdict(robot, box, spec, T_link7_box, spin_axis: int, *, table_height: float = 0.0,
                 velocity_margin: float = 0.9, acceleration_margin: float = 0.9) -> FlipVerdict:
    """Solve the flip's release programme (:func:`release_for_flip`) and say
    whether it lands."""
    nominal, least = flip_rotation(box, spec, spin_axis)
    try:
        target = release_for_flip(robot, box, spec, T_link7_box, spin_axis, table_height=table_height,
                                  velocity_margin=velocity_margin, acceleration_margin=acceleration_margin)
    except InfeasibleFlipError:
        return FlipVerdict(spec.turn, nominal, least, False, None)
    return FlipVerdict(spec.turn, nominal, least, True, target)
