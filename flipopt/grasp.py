"""The grasp and the key poses of a flip: above the box, pick, lift back above it.

A top-down grasp: the tcp's approach axis (tcp z) points straight down, its closing axis (tcp y)
lies along the box side the gripper takes, so the pads sit on the two faces across that side. The
release pose and twist are not here: they come from the flip physics through the planners.

All poses are ``T_world_tcp`` (4x4, world frame, metres); ``T_tcp_box`` is the box frame in the tcp
frame while held, ``T_link7_box`` the same in the iiwa link-7 frame (what ``flip.json`` records).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from flipopt.box import Box, BoxPose
from flipopt.errors import GraspError, InvalidValueError
from flipopt.robot.reach import check_top_down_reach

if TYPE_CHECKING:
    from flipopt.robot.model import RobotModel

APPROACH_HEIGHT_M = 0.10
"""Height of the above-object pose over the pick pose [m] (the paper's "slightly increased z")."""

CLEARANCE_M = 0.01
"""Clearance kept between fingers and box when open, and between fingertips and table [m]."""

SQUEEZE_M = 0.004
"""How far below the box's width the closed-gripper command goes, so the fingers press [m]."""


@dataclass(frozen=True)
class GripperGeometry:
    """What the grasp needs to know of the gripper (from the robot's ``robot.toml``).

    Attributes:
        stroke: largest gap between the pads [m].
        fingertip_beyond_tcp: how far the fingers reach past the tcp along its approach axis [m].
        palm_behind_tcp: distance from the tcp back to the palm along -tcp z [m].
        pad_friction: Coulomb coefficient of the pads [-].
        finger_speed: largest speed of each finger [m/s] (the WSG-50's 0.42 m/s).
        finger_width: each finger's width across the closing axis, along tcp x [m] (the WSG-50's 30 mm).
    """

    stroke: float
    fingertip_beyond_tcp: float
    palm_behind_tcp: float
    pad_friction: float
    finger_speed: float
    finger_width: float

    @classmethod
    def of(cls, robot: RobotModel) -> GripperGeometry:
        """Read from the robot description's ``robot.toml`` ([gripper]) and its finger stroke."""
        table = tomllib.loads(robot.description.toml_path.read_text()).get("gripper", {})
        try:
            return cls(robot.finger_stroke, float(table["fingertip_beyond_tcp"]),
                       float(table["palm_behind_tcp"]), float(table["pad_friction"]), float(table["finger_speed"]),
                       float(table["finger_width"]))
        except KeyError as exc:
            raise InvalidValueError(f"{robot.description.toml_path}: [gripper] needs {exc.args[0]!r}") from exc


@dataclass(frozen=True, eq=False)
class Grasp:
    """A top-down grasp of a box resting on the table, and its key poses.

    Attributes:
        box, box_pose, table_height: what is grasped and where [m, rad].
        grip_axis: the box axis (0 x, 1 y) the fingers close across; it is also the flip's spin axis.
        T_world_tcp_pick: the tcp at the pick [4x4].
        T_world_tcp_above: the tcp above the pick (pre-grasp and lift) [4x4].
        T_tcp_box: the box in the tcp frame while held [4x4].
        T_link7_tcp: the tcp in the link-7 frame [4x4] (fixed by the robot description).
        gap_open: finger gap before grasping and after release [m].
        gap_closed: finger gap commanded while holding [m] (below the box's width: the fingers press).
    """

    box: Box
    box_pose: BoxPose
    table_height: float
    grip_axis: int
    T_world_tcp_pick: np.ndarray
    T_world_tcp_above: np.ndarray
    T_tcp_box: np.ndarray
    T_link7_tcp: np.ndarray
    gap_open: float
    gap_closed: float

    @property
    def T_link7_box(self) -> np.ndarray:
        """The box frame in the link-7 frame while held [4x4]."""
        return self.T_link7_tcp @ self.T_tcp_box

    @property
    def width(self) -> float:
        """The box's size across the pads [m]."""
        return self.box.size[self.grip_axis]


def choose_grip_axis(box: Box, gripper: GripperGeometry) -> int:
    """The horizontal box axis to close across: narrower than the stroke (with clearance on both
    sides), not the longest (that one must stand up), and of largest inertia among those (stable spin)."""
    longest = box.longest_axis
    if longest == 2:
        raise GraspError(
            f"box {box.size} m rests with its longest side (z, {box.size[2]} m) vertical: it is already "
            "upright; give a box lying down (size along z not the largest)"
        )
    usable = 2 * CLEARANCE_M
    candidates = [a for a in (0, 1) if a != longest and box.size[a] <= gripper.stroke - usable]
    if not candidates:
        if box.is_cylinder:
            sides = f"its diameter, {box.size[1]:.3f} m"
        else:
            sides = ", ".join(f"{'xy'[a]} {box.size[a]:.3f} m" for a in (0, 1) if a != longest)
        raise GraspError(
            f"{box.describe()} is too wide for the gripper: the side across the pads ({sides}) must be at most "
            f"{gripper.stroke - usable:.3f} m (stroke {gripper.stroke:.3f} m less {usable:.3f} m clearance)"
        )
    inertia = np.diag(box.inertia)
    return max(candidates, key=lambda a: inertia[a])


def reference_closing_direction(x: float, y: float) -> np.ndarray:
    """The horizontal direction (world) normal to the arm's vertical plane through (x, y) [m] from the base
    axis (world axes, the base axis at the origin): the
    direction of the parallel pitch joints 2, 4, 6 when joints 1 points at (x, y) and 3, 5, 7 are zero.
    Which way along it the robot's own tcp closes at home is :func:`home_closing_direction`'s."""
    azimuth = math.atan2(y, x)
    return np.array([-math.sin(azimuth), math.cos(azimuth), 0.0])


def home_closing_direction(robot: RobotModel, x: float, y: float) -> np.ndarray:
    """The horizontal direction (world) the tcp's closing axis (tcp y) takes in the robot's home posture
    (its description's ``home_rad``) with joint 1 turned to (x, y) [m] from the base axis (world axes, the
    base axis at the origin): :func:`reference_closing_direction`, signed as the robot's hand sits on its
    flange. A grasp closing near it leaves joint 7 near its home value at the pick: the iiwa's WSG-50 closes
    along the reference at its home joint 7 = 0; the Panda's hand, turned -45 deg on its flange, closes
    against it at its home ("ready") joint 7 = 45 deg, where the reference alone put joint 7 near -135 deg."""
    reference = reference_closing_direction(x, y)
    home = np.array(robot.description.home_q, dtype=float)
    home[0] = 0.0  # the arm's plane is the base's x-z plane: the pitch axis is the base's y
    R_base_tcp = robot.T_world_base[:3, :3].T @ robot.frame_pose(home, robot.description.tcp_frame)[:3, :3]
    return reference if R_base_tcp[1, 1] >= 0.0 else -reference


def grasp_height(box: Box, gripper: GripperGeometry, centre_z: float, table_height: float) -> float:
    """The tcp's height [m, world z] for a top-down grasp of ``box`` lying with its centre at ``centre_z``:
    its centre height where that fits, else the nearest height at which the fingertips clear the table and
    the palm clears the box's top (each by :data:`CLEARANCE_M`). A box taller than the fingers reach at
    its centre is held above its centre (its centre of mass then lies below the grasp, which the launch
    and the flight take as any centre of mass off the grasp); a flat one is held at the fingertips'
    lowest height. Both bounds are lower bounds, so some height always works."""
    top_z = centre_z + 0.5 * box.size[2]
    lowest_for_fingertips = table_height + gripper.fingertip_beyond_tcp + CLEARANCE_M
    lowest_for_palm = top_z - gripper.palm_behind_tcp + CLEARANCE_M
    return max(centre_z, lowest_for_fingertips, lowest_for_palm)


def plan_grasp(
    box: Box,
    box_pose: BoxPose,
    robot: RobotModel,
    *,
    table_height: float = 0.0,
    approach_height: float = APPROACH_HEIGHT_M,
) -> Grasp:
    """The top-down grasp of ``box`` at ``box_pose``: among the two symmetric grasps (closing axis
    along +-box axis) the one whose closing axis is nearest the one the tcp has at home
    (:func:`home_closing_direction`), so joint 7 stays within +-90 deg of its home value at the pick and
    near it at a release in the arm's plane; at the height
    :func:`grasp_height` chooses.

    Raises:
        GraspError: the box is too wide for the stroke, or already upright.
        UnreachableError: the pick lies outside the arm's reach (checked before any solver sees it).
    """
    if not approach_height > 0:
        raise InvalidValueError(f"approach_height must be positive [m], got {approach_height}")
    gripper = GripperGeometry.of(robot)
    axis = choose_grip_axis(box, gripper)
    T_world_box = box_pose.transform(box, table_height)
    R_world_box = T_world_box[:3, :3]
    closing = R_world_box[:, axis]
    base = robot.T_world_base[:2, 3]  # the arm's vertical plane through the box holds the base axis
    if closing @ home_closing_direction(robot, box_pose.x - base[0], box_pose.y - base[1]) < 0:
        closing = -closing
    approach = np.array([0.0, 0.0, -1.0])
    R_world_tcp = np.column_stack([np.cross(closing, approach), closing, approach])

    tcp_z = grasp_height(box, gripper, T_world_box[2, 3], table_height)
    T_world_tcp_pick = np.eye(4)
    T_world_tcp_pick[:3, :3] = R_world_tcp
    T_world_tcp_pick[:3, 3] = [box_pose.x, box_pose.y, tcp_z]
    T_world_tcp_above = T_world_tcp_pick.copy()
    T_world_tcp_above[2, 3] += approach_height
    check_top_down_reach(robot, box_pose.x, box_pose.y, (T_world_tcp_pick[2, 3], T_world_tcp_above[2, 3]))

    T_tcp_box = np.linalg.inv(T_world_tcp_pick) @ T_world_box
    q0 = np.zeros(robot.dof)
    T_link7_tcp = np.linalg.inv(robot.frame_pose(q0, robot.description.link7_frame)) @ robot.frame_pose(
        q0, robot.description.tcp_frame)
    width = box.size[axis]
    return Grasp(
        box=box, box_pose=box_pose, table_height=table_height, grip_axis=axis,
        T_world_tcp_pick=T_world_tcp_pick, T_world_tcp_above=T_world_tcp_above, T_tcp_box=T_tcp_box,
        T_link7_tcp=T_link7_tcp, gap_open=min(gripper.stroke, width + 3 * CLEARANCE_M),
        gap_closed=max(0.0, width - SQUEEZE_M),
    )
