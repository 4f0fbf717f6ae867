"""What flips the arm can do: the largest in-air rotation within the limits, and why a flip is refused.

:func:`largest_rotation` solves the release-state programme of :mod:`flipopt.planners.release_target`
with the release angle about the spin axis free and the in-air rotation maximised; the joints on their
(scaled) velocity limits at the optimum are the binding limits.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from flipopt.errors import InfeasibleFlipError

POSITION_BINDING_RAD = 0.035
"""A joint (with its run-up) this close to a position limit counts as binding [rad] (the programme keeps 0.03)."""


@dataclass(frozen=True)
class RotationLimit:
    """The largest in-air rotation within the limits.

    Attributes:
        rotation: release to first contact [rad]; spin [rad/s]; flight_time [s]; impact_speed [m/s].
        binding: the limits active there, e.g. ``iiwa_joint_2 velocity`` (at the scaled velocity limit) or
            ``iiwa_joint_6 position`` (the joint or its run-up at its position limit).
        velocity_margin: the fraction of the velocity limits it was computed for.
    """

    rotation: float
    spin: float
    flight_time: float
    impact_speed: float
    binding: tuple[str, ...]
    velocity_margin: float

    def summary(self) -> str:
        return (f"largest rotation {self.rotation:.3f} rad ({math.degrees(self.rotation):.0f} deg) at "
                f"{self.spin:.2f} rad/s, {self.flight_time:.3f} s of flight, {self.impact_speed:.2f} m/s impact; "
                f"binding: {', '.join(self.binding) or 'none'} (at {self.velocity_margin:.2f} of the velocity limits)")


@functools.lru_cache(maxsize=16)
def _largest_rotation(robot, box, T_key, spin_axis, table_height, velocity_margin, acceleration_margin):
    from flipopt.physics import FlipSpec
    from flipopt.planners.release_target import ReleaseProgramme

    programme = ReleaseProgramme(robot, box, FlipSpec("half"), np.array(T_key), spin_axis,
                                 table_height=table_height, velocity_margin=velocity_margin,
                                 acceleration_margin=acceleration_margin, maximise_rotation=True)
    target = programme.solve(n_starts=12)
    lim = robot.limits
    ratios = np.abs(target.qd) / (lim.velocity * velocity_margin)
    binding = [f"{lim.names[i]} velocity" for i in np.flatnonzero(ratios > 0.995)]
    room = np.minimum(target.q - lim.lower, lim.upper - target.q) - 0.5 * target.run_up_time * np.abs(target.qd)
    binding += [f"{lim.names[i]} position" for i in np.flatnonzero(room < POSITION_BINDING_RAD)]
    binding = tuple(binding)
    return RotationLimit(target.rotation, target.spin, target.flight_time, target.impact_speed, binding,
                         velocity_margin)


def largest_rotation(robot, box, T_link7_box, spin_axis: int, *, table_height: float = 0.0,
                     velocity_margin: float = 0.9, acceleration_margin: float = 0.9) -> RotationLimit:
    """The largest in-air rotation [rad] of ``box`` held at ``T_link7_box`` within the scaled limits."""
    T_key = tuple(tuple(round(float(x), 12) for x in row) for row in np.asarray(T_link7_box))
    return _largest_rotation(robot, box, T_key, spin_axis, table_height, velocity_margin, acceleration_margin)


def explain_infeasible(robot, box, spec, T_link7_box, spin_axis, table_height, velocity_margin,
                       acceleration_margin) -> InfeasibleFlipError:
    """An InfeasibleFlipError for ``spec`` that names the binding limits and the largest feasible rotation."""
    from flipopt.physics import window_top_for_spin

    top = window_top_for_spin(box, spin_axis, box.longest_axis)
    asked = spec.upright_turn - spec.aimed_tilt(top)
    try:
        limit = largest_rotation(robot, box, T_link7_box, spin_axis, table_height=table_height,
                                 velocity_margin=velocity_margin, acceleration_margin=acceleration_margin)
    except InfeasibleFlipError:
        return InfeasibleFlipError(
            f"the {spec.turn} flip ({asked:.3f} rad in the air) is not feasible, and no release within "
            f"{velocity_margin:.2f} of the velocity limits lands any flip of this box")
    return InfeasibleFlipError(
        f"the {spec.turn} flip needs {asked:.3f} rad ({math.degrees(asked):.0f} deg) of rotation in the air; within "
        f"{velocity_margin:.2f} of the joint velocity limits the {limit.summary()}"
    )
