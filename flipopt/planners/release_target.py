"""Release targets for the sequential planners (``ik``, ``ruckig``): a release configuration and joint
velocity within the limits that give the held box a release state landing in the window.

A small CasADi/IPOPT programme over the release state alone (q, qd, flight time) with the launch
condition of :mod:`flipopt.planners.launch`, velocity limits scaled by the planning margin, and room
around q for a straight joint-space run-up and follow-through at the acceleration limits (the paper's
"follow-through"). Costs: impact speed (the landing tolerates more tilt error at low impact speed),
then spin (a slower spin tolerates more timing error).

The release state does not depend on where the box lay: it is solved once per box, flip, grasp frame
and margins (cached), then turned about the base axis (joint 1) towards the box, which turns the
release and the landing with it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from flipopt.errors import InfeasibleFlipError
from flipopt.planners.launch import LaunchGeometry, add_launch_constraints

RUN_UP_SLACK = 1.15
"""Run-up and follow-through are this much longer than uniform acceleration at the limit needs."""

POSITION_MARGIN_RAD = 0.03
"""Release configuration and its run-up stay this far inside the position limits [rad]."""

N_STARTS = 8
"""Seeded starting points of the release programme (the best solution is kept)."""


@dataclass(frozen=True, eq=False)
class ReleaseTarget:
    """A release the arm can make within its limits.

    Attributes:
        q, qd: release configuration [rad] and joint velocity [rad/s], (7,).
        run_up_time: time to reach qd from rest (and to stop from it) at the scaled acceleration limits
            along a straight joint-space line [s].
        centre, centre_velocity, omega: the box at release (world frame) [m, m/s, rad/s].
        flight_time: release to the aimed contact [s]; impact_speed [m/s]; spin [rad/s].
        rotation: the box's rotation in the air, release to contact [rad].
        velocity_ratio: largest |qd_i| / published limit_i [-].
        iterations, status: the solver's.
    """

    q: np.ndarray
    qd: np.ndarray
    rotation: float
    run_up_time: float
    centre: np.ndarray
    centre_velocity: np.ndarray
    omega: np.ndarray
    flight_time: float
    impact_speed: float
    spin: float
    velocity_ratio: float
    iterations: int
    status: str

    def turned(self, delta: float) -> "ReleaseTarget":
        """The same release turned by ``delta`` [rad] about the base axis (joint 1 moves by delta)."""
        c, s = math.cos(delta), math.sin(delta)
        Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        q = self.q.copy()
        q[0] += delta
        return ReleaseTarget(q, self.qd, self.rotation, self.run_up_time, Rz @ self.centre, Rz @ self.centre_velocity,
                             Rz @ self.omega, self.flight_time, self.impact_speed, self.spin,
                             self.velocity_ratio, self.iterations, self.status)


class ReleaseProgramme:
    """The release-state programme for one box, flip, grasp frame and set of margins (built once)."""

    def __init__(self, robot, box, spec, T_link7_box, spin_axis: int, *, table_height: float = 0.0,
                 velocity_margin: float = 0.9, acceleration_margin: float = 0.9, maximise_rotation: bool = False):
        import casadi as ca

        from flipopt.robot.symbolic import SymbolicKinematics

        self.robot, self.spec = robot, spec
        lim = robot.limits
        self.geometry = LaunchGeometry.of(box, spec, T_link7_box, spin_axis, table_height)
        opti = ca.Opti()
        q, qd, t_run = opti.variable(7), opti.variable(7), opti.variable()
        # maximising the rotation: any release angle about the spin axis (k = 1, phi0 = 0, wide band)
        band = math.pi - 0.05 if maximise_rotation else None
        launch = add_launch_constraints(opti, SymbolicKinematics(robot), q, qd, self.geometry,
                                        **({"angle_band": band} if band else {}))
        vmax = lim.velocity * velocity_margin
        amax = lim.acceleration * acceleration_margin
        lo, hi = lim.lower + POSITION_MARGIN_RAD, lim.upper - POSITION_MARGIN_RAD
        opti.subject_to(opti.bounded(-vmax, qd, vmax))
        opti.subject_to(t_run * amax >= qd)
        opti.subject_to(t_run * amax >= -qd)
        run_up = 0.5 * RUN_UP_SLACK * t_run * qd
        for position in (q, q - run_up, q + run_up):
            opti.subject_to(opti.bounded(lo, position, hi))
        # joint 1 is turned towards the box afterwards: keep the release near its middle
        opti.subject_to(opti.bounded(-math.pi / 2, q[0], math.pi / 2))
        impact_speed2 = launch.impact_vz**2 + launch.centre_velocity[0] ** 2 + launch.centre_velocity[1] ** 2
        regulariser = 1e-3 * ca.sumsqr(qd / lim.velocity) + 1e-2 * t_run
        if maximise_rotation:
            opti.minimize(-launch.spin * launch.flight_time + regulariser)
        else:
            opti.minimize(impact_speed2 + 0.05 * launch.spin**2 + regulariser)
        opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "max_iter": 400})
        self._opti, self._q, self._qd, self._t_run, self._launch = opti, q, qd, t_run, launch
        self._lim = lim

    def solve(self, n_starts: int = N_STARTS, seed: int = 0) -> ReleaseTarget:
        """The best release over ``n_starts`` seeded starting points.

        Raises:
            InfeasibleFlipError: no start converged; the message names the flip and the margins.
        """
        rng = np.random.default_rng(seed)
        best: ReleaseTarget | None = None
        best_cost = math.inf
        statuses = []
        for _ in range(n_starts):
            self._opti.set_initial(self._q, rng.uniform(0.6 * self._lim.lower, 0.6 * self._lim.upper))
            self._opti.set_initial(self._qd, rng.uniform(-0.5, 0.5, 7) * self._lim.velocity)
            self._opti.set_initial(self._t_run, 0.3)
            try:
                sol = self._opti.solve()
            except RuntimeError:
                statuses.append(self._opti.stats()["return_status"])
                continue
            cost = float(sol.value(self._opti.f))
            if cost < best_cost:
                best_cost, best = cost, self._target(sol)
        if best is None:
            raise InfeasibleFlipError(
                f"no release within the limits lands the {self.spec.turn} flip (solver: "
                f"{', '.join(sorted(set(statuses)))})"
            )
        return best

    def _target(self, sol) -> ReleaseTarget:
        L = self._launch
        vc = np.asarray(sol.value(L.centre_velocity)).ravel()
        qd = np.asarray(sol.value(self._qd)).ravel()
        impact = math.hypot(float(sol.value(L.impact_vz)), math.hypot(vc[0], vc[1]))
        stats = self._opti.stats()
        return ReleaseTarget(
            q=np.asarray(sol.value(self._q)).ravel(), qd=qd,
            rotation=float(sol.value(L.spin * L.flight_time)), run_up_time=RUN_UP_SLACK * float(sol.value(self._t_run)),
            centre=np.asarray(sol.value(L.centre)).ravel(), centre_velocity=vc,
            omega=np.asarray(sol.value(L.omega)).ravel(), flight_time=float(sol.value(L.flight_time)),
            impact_speed=impact, spin=float(sol.value(L.spin)),
            velocity_ratio=float(np.max(np.abs(qd) / self._lim.velocity)),
            iterations=int(stats["iter_count"]), status=str(stats["return_status"]),
        )


@functools.lru_cache(maxsize=32)
def _cached_target(robot, box, turn, aim, T_key, spin_axis, table_height, velocity_margin, acceleration_margin):
    from flipopt.physics import FlipSpec

    spec = FlipSpec(turn, aim)
    programme = ReleaseProgramme(robot, box, spec, np.array(T_key), spin_axis, table_height=table_height,
                                 velocity_margin=velocity_margin, acceleration_margin=acceleration_margin)
    try:
        return programme.solve()
    except InfeasibleFlipError as exc:
        from flipopt.planners.feasibility import explain_infeasible

        raise explain_infeasible(robot, box, spec, np.array(T_key), spin_axis, table_height, velocity_margin,
                                 acceleration_margin) from exc


def find_release_target(robot, grasp, request, q_pick: np.ndarray) -> ReleaseTarget:
    """The release for ``request`` (cached per box, flip, grasp frame and margins), turned about the
    base axis so that joint 1 stays as close as its limits allow to its value at the pick."""
    T_key = tuple(tuple(round(float(x), 12) for x in row) for row in grasp.T_link7_box)
    target = _cached_target(robot, request.box, request.flip.turn, request.flip.aim, T_key, grasp.grip_axis,
                            request.table_height, request.velocity_margin, request.acceleration_margin)
    lo, hi = robot.limits.lower[0] + POSITION_MARGIN_RAD, robot.limits.upper[0] - POSITION_MARGIN_RAD
    run = 0.5 * target.run_up_time * abs(target.qd[0])  # joint 1's run-up and follow-through
    q1 = float(np.clip(q_pick[0], lo + run, hi - run))
    return target.turned(q1 - target.q[0])
