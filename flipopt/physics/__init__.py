"""Flip physics: free flight of a box, the landing window, the paper's equations and the release problem.

Knows nothing of robots. World frame: z up, table plane at ``table_height`` [m], gravity along -z.

The package imports without SciPy (its modules import it where a flight is integrated or a root found),
so that a plan's request and ``opt``'s store key need none of SciPy's 0.35 s
(:mod:`flipopt.planners.opt_key`); :func:`import_scipy` imports those parts at once, as a planner does
when it is built.
"""

from flipopt.physics.flight import (
    GRAVITY,
    BoxState,
    Flight,
    ballistic_position,
    ballistic_velocity,
    lowest_corner,
    matrix_from_quaternion,
    quaternion_from_matrix,
    rotation_about_axis,
    simulate_flight,
)
from flipopt.physics.landing import (
    DEFAULT_AIM,
    DEFAULT_TURN,
    HALF_FLIP_AIM,
    TURNS_TO_UPRIGHT,
    FlipSpec,
    Landing,
    default_aim,
    default_spin_axis,
    evaluate_landing,
    resolve_spin_axis,
    support_width,
    window_top_for_spin,
    window_top_upright,
)
from flipopt.physics.paper import (
    centre_above_lowest_point,
    fall_time,
    general_delta_h,
    general_required_spin,
    paper_delta_h,
    paper_delta_theta,
    paper_follow_through_angle,
    paper_required_omega,
    paper_t_fall_from_height,
    paper_t_fall_from_spin,
    paper_theta0,
    paper_throw_duration,
)
from flipopt.physics.release import (
    DEFAULT_MAX_SPIN,
    ReleaseSolution,
    TiltSensitivity,
    best_release,
    late_release_state,
    nominal_release_orientation,
    release_solutions,
    sensitivity,
    solve_release,
)



def import_scipy() -> None:
    """Import the SciPy modules the flight and the root finding call (``scipy.integrate``,
    ``scipy.optimize``: about 0.35 s in a fresh process); a planner does when it is built, so that no
    timed plan pays for them."""
    import scipy.integrate
    import scipy.optimize  # noqa: F401


__all__ = [
    "GRAVITY", "BoxState", "Flight", "ballistic_position", "ballistic_velocity", "lowest_corner",
    "matrix_from_quaternion", "quaternion_from_matrix", "rotation_about_axis", "simulate_flight",
    "DEFAULT_AIM", "DEFAULT_TURN", "HALF_FLIP_AIM", "TURNS_TO_UPRIGHT", "FlipSpec", "Landing", "default_aim",
    "default_spin_axis", "evaluate_landing",
    "resolve_spin_axis", "support_width", "window_top_for_spin", "window_top_upright",
    "centre_above_lowest_point", "fall_time", "general_delta_h", "general_required_spin", "paper_delta_h",
    "paper_delta_theta", "paper_follow_through_angle", "paper_required_omega", "paper_t_fall_from_height",
    "paper_t_fall_from_spin", "paper_theta0", "paper_throw_duration",
    "DEFAULT_MAX_SPIN", "ReleaseSolution", "TiltSensitivity", "best_release", "late_release_state",
    "nominal_release_orientation", "release_solutions", "sensitivity", "solve_release", "import_scipy",
]
