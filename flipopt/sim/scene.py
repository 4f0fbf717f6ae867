"""The simulated cell in PyBullet: the iiwa 14 + WSG-50 at the world origin, the table, the box,
an overhead depth camera and a side camera.

World frame: z up, the robot's base at ``robot.T_world_base`` (the origin by default), the table
top at ``table_height`` [m]. The table is a static box (:data:`TABLE_HALF_EXTENTS_M`), not PyBullet's
plane: Bullet finds a box's contacts with a plane one point a step, so an edge landing at 3 m/s was
struck on one corner first and gained up to 0.56 m/s along the edge, which no symmetric impact can
give; box-box contact finds the whole edge at once (``docs/simulation.md``).

Deterministic: a fixed time step, a fixed solver iteration count and deterministic contact pairs; the
same calls give the same states. PyBullet's default linear and angular damping (0.04) is switched off
for the box (free flight must be free).

PyBullet enforces no URDF velocity limits: the executor passes ``maxVelocity`` and ``force`` from the
robot's limits on every motor command (:mod:`flipopt.sim.executor`).
"""

from __future__ import annotations

import math
import os
import sys
import tomllib
from dataclasses import dataclass
from types import ModuleType

import numpy as np
from numpy.typing import ArrayLike

from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError
from flipopt.grasp import GripperGeometry
from flipopt.physics import BoxState
from flipopt.placement import TABLE_HALF_SIZE_M
from flipopt.robot.model import RobotModel



@dataclass(frozen=True)
class CameraConfig:
    """A pinhole camera: where it is and looks, its vertical field of view [deg], image size [px] and
    clipping planes [m]."""

    position: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float]
    fov_deg: float = 60.0
    width: int = 640
    height: int = 480
    near: float = 0.1
    far: float = 2.5

    def __post_init__(self) -> None:
        if not (0 < self.fov_deg < 180 and self.width > 0 and self.height > 0 and 0 < self.near < self.far):
            raise InvalidValueError(f"CameraConfig: bad field of view, size or clipping planes: {self}")


OVERHEAD_CAMERA = CameraConfig(position=(0.0, 0.0, 1.75), target=(0.0, 0.0, 0.0), up=(1.0, 0.0, 0.0),
                               fov_deg=62.0, width=640, height=480, near=0.1, far=2.5)
"""Straight above the robot's base, looking down (the paper's "camera placed high above the scene"):
1.75 m up, above the arm at its perception pose (straight up, 1.46 m to the tcp); it sees about
+-1.4 m by +-1.05 m of the table, 3 mm a pixel."""

SIDE_CAMERA = CameraConfig(position=(0.9, -2.0, 0.75), target=(0.45, 0.0, 0.35), up=(0.0, 0.0, 1.0),
                           fov_deg=50.0, width=480, height=360, near=0.1, far=5.0)
"""For pictures of the flip."""

TABLE_HALF_EXTENTS_M = (*TABLE_HALF_SIZE_M, 0.05)
"""Half extents of the static table box [m]: its top at ``table_height`` covers the camera's +-1.4 m
view and every landing; 0.1 m thick."""


@dataclass(frozen=True)
class SimConfig:
    """The simulation's settings.

    Attributes:
        time_step_s: physics step [s] (1 kHz by default: release outcomes differ at 240 Hz,
            docs/notebook/experiments.md).
        solver_iterations: PyBullet's constraint solver iterations per step.
        table_friction: Coulomb coefficient of the table [-]; table_restitution [-].
        overhead, side: the cameras.
        contact_breaking_threshold_m: how far apart Bullet keeps a cached contact point before dropping
            it [m] (Bullet's own default, 0.02, set explicitly).
        held_cylinder_breaking_threshold_m: the same for the contacts a cylinder makes with the robot in a
            run [m]: set after the run's first step (the can's contact with the table keeps the default)
            until the can leaves the fingers; None: the default throughout. Bullet fixes a contact
            manifold's threshold when the pair first meets, and met the pads and a can through cached
            points, some with normals along the can's axis (a curved surface has none), which held the
            pads on the can as they opened and kicked it off its spin; with 1 mm there are none
            (docs/objects.md, "The soup can: stale contacts in the hand").
    """

    time_step_s: float = 1e-3
    solver_iterations: int = 150
    table_friction: float = 0.6
    table_restitution: float = 0.0
    overhead: CameraConfig = OVERHEAD_CAMERA
    side: CameraConfig = SIDE_CAMERA
    contact_breaking_threshold_m: float = 0.02
    held_cylinder_breaking_threshold_m: float | None = 0.001

    def __post_init__(self) -> None:
        if not 0 < self.time_step_s <= 0.01:
            raise InvalidValueError(f"SimConfig.time_step_s must lie in (0, 0.01] s, got {self.time_step_s}")
        if not 0 < self.table_friction <= 2:
            raise InvalidValueError(f"SimConfig.table_friction must lie in (0, 2], got {self.table_friction}")
        for name in ("contact_breaking_threshold_m", "held_cylinder_breaking_threshold_m"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and 0 < value <= 0.05):
                raise InvalidValueError(f"SimConfig.{name} must lie in (0, 0.05] m, got {value}")


@dataclass(frozen=True, eq=False)
class CameraImage:
    """One rendering: colour (H, W, 3) uint8, PyBullet's non-linear depth buffer (H, W) in [0, 1], the
    view and projection matrices (4x4, OpenGL convention, so clip = P V x_world) and the camera."""

    rgb: np.ndarray
    depth_buffer: np.ndarray
    view: np.ndarray
    projection: np.ndarray
    camera: CameraConfig


def import_pybullet() -> ModuleType:
    """The ``pybullet`` module, imported with the C library's ``pybullet build time`` banner (written to
    the process's stderr on the first import) silenced; later imports are the cached module."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no stderr descriptor to silence
        import pybullet

        return pybullet
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    return pybullet


class Scene:
    """One PyBullet world (DIRECT, no display) with the robot, the table and the box.

    Args:
        box: the box; its friction and restitution are the box's own.
        robot: the :class:`flipopt.robot.model.RobotModel` whose URDF and base pose to load.
        config: simulation settings.
        table_height: the table plane's height [m].
    """

    def __init__(self, box: Box, robot: RobotModel | None = None, config: SimConfig = SimConfig(),
                 table_height: float = 0.0):
        self.pb = pb = import_pybullet()
        self.box, self.config, self.table_height = box, config, table_height
        self.robot = robot or RobotModel()
        self.client = pb.connect(pb.DIRECT)
        c = self.client
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0, 0, -9.81, physicsClientId=c)
        pb.setTimeStep(config.time_step_s, physicsClientId=c)
        pb.setPhysicsEngineParameter(numSolverIterations=config.solver_iterations, deterministicOverlappingPairs=1,
                                     contactBreakingThreshold=config.contact_breaking_threshold_m, physicsClientId=c)
        table = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=TABLE_HALF_EXTENTS_M, physicsClientId=c)
        self.table_id = pb.createMultiBody(0, table, basePosition=(0, 0, table_height - TABLE_HALF_EXTENTS_M[2]),
                                           physicsClientId=c)
        pb.changeDynamics(self.table_id, -1, lateralFriction=config.table_friction,
                          restitution=config.table_restitution, physicsClientId=c)
        self._load_robot()
        self._load_box()

    # --- construction ------------------------------------------------------------------------------
    def _load_robot(self) -> None:
        pb, c = self.pb, self.client
        T = self.robot.T_world_base
        from scipy.spatial.transform import Rotation

        quat = Rotation.from_matrix(T[:3, :3]).as_quat()
        self.robot_id = pb.loadURDF(str(self.robot.description.urdf_path), basePosition=T[:3, 3],
                                    baseOrientation=quat, useFixedBase=True,
                                    flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        joints, links = {}, {}
        for i in range(pb.getNumJoints(self.robot_id, physicsClientId=c)):
            info = pb.getJointInfo(self.robot_id, i, physicsClientId=c)
            joints[info[1].decode()] = i
            links[info[12].decode()] = i
        self.joint_index, self.link_index = joints, links
        d = self.robot.description
        self.arm_joints = [joints[n] for n in d.arm_joints]
        self.finger_joints = [joints[n] for n in d.finger_joints]
        # the two fingers are one mechanism: a gear ties the right finger to the left one
        left, right = self.finger_joints
        gear = pb.createConstraint(self.robot_id, left, self.robot_id, right, pb.JOINT_GEAR, (0, 1, 0), (0, 0, 0),
                                   (0, 0, 0), physicsClientId=c)
        pb.changeConstraint(gear, gearRatio=-1, maxForce=1000, erp=0.8, physicsClientId=c)
        self._gear = gear
        pb.setJointMotorControl2(self.robot_id, right, pb.VELOCITY_CONTROL, force=0, physicsClientId=c)
        gripper = GripperGeometry.of(self.robot)  # the keys the grasp reads too, read once
        self.pad_friction, self.finger_speed = gripper.pad_friction, gripper.finger_speed
        table = tomllib.loads(d.toml_path.read_text()).get("gripper", {})
        try:  # the cell's own: no robot's figures as defaults
            self.finger_force, self.pad_stiffness, self.pad_damping = (
                float(table[key]) for key in ("finger_force", "pad_stiffness", "pad_damping"))
        except KeyError as exc:
            raise InvalidValueError(f"{d.toml_path}: [gripper] needs {exc.args[0]!r} (docs/robots.md)") from exc
        for i in self.finger_joints:
            pb.changeDynamics(self.robot_id, i, lateralFriction=self.pad_friction, contactStiffness=self.pad_stiffness,
                              contactDamping=self.pad_damping, physicsClientId=c)
        for i in range(-1, pb.getNumJoints(self.robot_id, physicsClientId=c)):
            pb.changeDynamics(self.robot_id, i, linearDamping=0, angularDamping=0, jointDamping=0,
                              physicsClientId=c)

    def _load_box(self) -> None:
        pb, c, box = self.pb, self.client, self.box
        if box.is_cylinder:
            # Bullet's cylinder stands along its local z: turn it onto the box frame's x axis
            radius, length = 0.5 * box.size[1], box.size[0]
            turn = (0.0, float(np.sin(np.pi / 4)), 0.0, float(np.cos(np.pi / 4)))
            col = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=radius, height=length,
                                          collisionFrameOrientation=turn, physicsClientId=c)
            vis = pb.createVisualShape(pb.GEOM_CYLINDER, radius=radius, length=length, visualFrameOrientation=turn,
                                       rgbaColor=(0.75, 0.2, 0.15, 1), physicsClientId=c)
        else:
            half = box.half_extents.tolist()
            col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
            vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=(0.85, 0.65, 0.35, 1),
                                       physicsClientId=c)
        # Bullet's base frame is the body's inertial frame: at the centre of mass, along the principal axes
        self._R_box_inertial, principal = _principal_axes(box)
        inertial = {}
        if box.has_com_offset:
            from scipy.spatial.transform import Rotation

            inertial = dict(baseInertialFramePosition=box.com.tolist(),
                            baseInertialFrameOrientation=Rotation.from_matrix(self._R_box_inertial).as_quat().tolist())
        self.box_id = pb.createMultiBody(box.mass, col, vis, basePosition=(0, 0, -10), physicsClientId=c, **inertial)
        pb.changeDynamics(self.box_id, -1, lateralFriction=box.friction, restitution=box.restitution,
                          linearDamping=0, angularDamping=0, rollingFriction=0, spinningFriction=0,
                          physicsClientId=c)
        if box.is_cylinder or box.has_com_offset:
            # a turned shape is a compound one, whose inertia Bullet takes from its bounding box, and an
            # offset centre of mass moves it: set it
            pb.changeDynamics(self.box_id, -1, localInertiaDiagonal=principal.tolist(), physicsClientId=c)
        if box.is_cylinder:
            # Bullet meets a cylinder and a pad in one point, which holds no torque about the pad's normal:
            # the can turned in the hand (60 deg from pick to release in a probe). A rubber pad pressed on a
            # can meets it along a line PAD_LINE_M long, whose friction holds up to mu N l / 4 (uniform
            # pressure): give the pads that torsional friction. Bullet's pair coefficient is
            # spinning_pad * friction_can + spinning_can * friction_pad, so only the pad-can pair gets it
            # (the can's own is 0), and only in a cell that holds a cylinder.
            for i in self.finger_joints:
                pb.changeDynamics(self.robot_id, i, spinningFriction=self.pad_friction * PAD_LINE_M / 4,
                                  physicsClientId=c)

    # --- state -------------------------------------------------------------------------------------
    def reset_arm(self, q: ArrayLike, finger_gap: float = 0.0) -> None:
        """Teleport the arm to ``q`` (7,) [rad] at rest and the fingers to ``finger_gap`` [m]."""
        q = self.robot.check_configuration(q)
        for i, value in zip(self.arm_joints, q, strict=True):
            self.pb.resetJointState(self.robot_id, i, float(value), 0.0, physicsClientId=self.client)
        for i in self.finger_joints:
            self.pb.resetJointState(self.robot_id, i, 0.5 * finger_gap, 0.0, physicsClientId=self.client)

    def place_box(self, pose: BoxPose, *, standing: bool = False) -> None:
        """The box at rest on the table at ``pose``; ``standing``: on its end face instead (box x up,
        its y axis at ``pose.yaw`` from world x; e.g. a can standing upright)."""
        self.hold_contacts(False)  # a box just placed is not in the hand
        T = pose.transform(self.box, self.table_height)
        if standing:
            up = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # box x along world z
            c, s = math.cos(pose.yaw), math.sin(pose.yaw)
            R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ up
            T[:3, :3] = R
            T[2, 3] = self.table_height + 0.5 * self.box.size[0]
        self.set_box_state(BoxState(T[:3, 3], T[:3, :3]))

    def set_box_state(self, state: BoxState) -> None:
        """Teleport the box to a :class:`flipopt.physics.BoxState` (pose and velocities, world frame)."""
        from scipy.spatial.transform import Rotation

        pb, c, box = self.pb, self.client, self.box
        quat = Rotation.from_matrix(state.R_world_box @ self._R_box_inertial).as_quat()
        pb.resetBasePositionAndOrientation(self.box_id, state.com_world(box).tolist(), quat.tolist(), physicsClientId=c)
        pb.resetBaseVelocity(self.box_id, state.com_velocity(box).tolist(), state.omega_world.tolist(),
                             physicsClientId=c)

    def box_state(self) -> BoxState:
        """The box's :class:`flipopt.physics.BoxState` now (world frame)."""
        pb, c = self.pb, self.client
        pos, quat = pb.getBasePositionAndOrientation(self.box_id, physicsClientId=c)
        v, w = pb.getBaseVelocity(self.box_id, physicsClientId=c)
        R = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
        if not self.box.has_com_offset:
            return BoxState(np.array(pos), _orthonormal(R), np.array(v), np.array(w))
        R_box = _orthonormal(R @ self._R_box_inertial.T)
        return BoxState.from_com(self.box, np.array(pos), R_box, np.array(v), np.array(w))

    def arm_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) of the arm now [rad, rad/s]."""
        states = self.pb.getJointStates(self.robot_id, self.arm_joints, physicsClientId=self.client)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def finger_gap(self) -> float:
        """The gap between the pads now [m]."""
        states = self.pb.getJointStates(self.robot_id, self.finger_joints, physicsClientId=self.client)
        return float(states[0][0] + states[1][0])

    def box_touches(self, other: str) -> bool:
        """Whether the box touches ``"table"`` or ``"robot"`` now."""
        body = {"table": self.table_id, "robot": self.robot_id}[other]
        return bool(self.pb.getContactPoints(self.box_id, body, physicsClientId=self.client))

    def hold_contacts(self, held: bool) -> None:
        """Whether the box is in the hand: a cylinder's cached contacts are then dropped beyond
        ``config.held_cylinder_breaking_threshold_m`` instead of the default (no change for a box, or
        when that setting is None)."""
        tight = self.config.held_cylinder_breaking_threshold_m
        if not self.box.is_cylinder or tight is None:
            return
        threshold = tight if held else self.config.contact_breaking_threshold_m
        self.pb.setPhysicsEngineParameter(contactBreakingThreshold=threshold, physicsClientId=self.client)

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps."""
        for _ in range(n):
            self.pb.stepSimulation(physicsClientId=self.client)

    # --- cameras -----------------------------------------------------------------------------------
    def render(self, camera: CameraConfig | None = None) -> CameraImage:
        """Render ``camera`` (default: the overhead one) with the tiny renderer (no display needed)."""
        pb, cam = self.pb, camera or self.config.overhead
        view = pb.computeViewMatrix(cam.position, cam.target, cam.up, physicsClientId=self.client)
        proj = pb.computeProjectionMatrixFOV(cam.fov_deg, cam.width / cam.height, cam.near, cam.far,
                                             physicsClientId=self.client)
        _, _, rgba, depth, _ = pb.getCameraImage(cam.width, cam.height, view, proj, renderer=pb.ER_TINY_RENDERER,
                                                 physicsClientId=self.client)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(cam.height, cam.width, 4)[:, :, :3]
        depth = np.asarray(depth, dtype=float).reshape(cam.height, cam.width)
        # PyBullet's matrices are column-major lists
        return CameraImage(rgb, depth, np.array(view).reshape(4, 4).T, np.array(proj).reshape(4, 4).T, cam)

    # --- life cycle --------------------------------------------------------------------------------
    def close(self) -> None:
        """Disconnect from PyBullet."""
        if self.client is not None:
            self.pb.disconnect(physicsClientId=self.client)
            self.client = None

    def __enter__(self) -> Scene:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


PAD_LINE_M = 0.025
"""Length of the line along which a WSG-50 pad meets a can lying across the fingers [m]: the pad's
width along the can's axis (the finger's 25 mm collision box, ``robots/iiwa14_wsg50``)."""


def _principal_axes(box: Box) -> tuple[np.ndarray, np.ndarray]:
    """The box's principal axes of inertia about its centre of mass as the columns of a rotation in the box
    frame, and its principal moments [kg m^2]: the box frame and the diagonal when it has no products of
    inertia."""
    inertia = box.inertia
    if not box.has_products_of_inertia:
        return np.eye(3), np.diag(inertia).copy()
    moments, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 2] = -axes[:, 2]
    return axes, moments


def _orthonormal(R: np.ndarray) -> np.ndarray:
    """Nearest rotation to R (PyBullet's quaternion-to-matrix rounds to ~1e-8)."""
    u, _, vt = np.linalg.svd(R)
    return u @ vt
