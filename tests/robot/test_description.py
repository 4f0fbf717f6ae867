"""The robot description: it loads in Pinocchio and PyBullet, both agree, and its limits are KUKA's."""

import tomllib
import xml.etree.ElementTree as ET

import numpy as np
import pybullet as p
import pybullet_data
import pytest

from flipopt.robot.limits import PUBLISHED_IIWA14_LIMITS_DEG
from flipopt.robot.model import RobotDescription


@pytest.fixture(scope="module")
def bullet():
    client = p.connect(p.DIRECT)
    yield client
    p.disconnect(client)


def _load(bullet, path):
    body = p.loadURDF(str(path), useFixedBase=True, physicsClientId=bullet)
    links = {p.getJointInfo(body, i, physicsClientId=bullet)[12].decode(): i
             for i in range(p.getNumJoints(body, physicsClientId=bullet))}
    joints = {p.getJointInfo(body, i, physicsClientId=bullet)[1].decode(): i
              for i in range(p.getNumJoints(body, physicsClientId=bullet))}
    return body, links, joints


def _bullet_pose(bullet, body, link):
    state = p.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=bullet)
    T = np.eye(4)
    T[:3, :3] = np.array(p.getMatrixFromQuaternion(state[5])).reshape(3, 3)
    T[:3, 3] = state[4]
    return T


def test_link7_and_tcp_agree_between_pinocchio_and_pybullet(robot, bullet, rng):
    body, links, joints = _load(bullet, robot.description.urdf_path)
    worst = 0.0
    for _ in range(200):
        q = robot.random_configuration(rng)
        for name, value in zip(robot.description.arm_joints, q, strict=True):
            p.resetJointState(body, joints[name], value, physicsClientId=bullet)
        poses = robot.frame_poses(q, ["iiwa_link_7", "flange", "tcp"])
        for frame, T in poses.items():
            T_bullet = _bullet_pose(bullet, body, links[frame])
            worst = max(worst, np.abs(T_bullet[:3, 3] - T[:3, 3]).max())
            assert np.allclose(T_bullet[:3, :3], T[:3, :3], atol=1e-6), frame
    assert worst < 1e-6


def test_link7_is_pybullet_data_iiwa_link7(robot, bullet, rng):
    """Same joint conventions as pybullet_data's kuka_iiwa/model.urdf (whose pi is rounded to 1e-11)."""
    body, links, _ = _load(bullet, pybullet_data.getDataPath() + "/kuka_iiwa/model.urdf")
    for _ in range(50):
        q = robot.random_configuration(rng)
        for i, value in enumerate(q):
            p.resetJointState(body, i, value, physicsClientId=bullet)
        T = robot.frame_pose(q, "iiwa_link_7")
        T_bullet = _bullet_pose(bullet, body, links["lbr_iiwa_link_7"])
        assert np.allclose(T_bullet, T, atol=2e-6)


def test_zero_configuration_points_straight_up(robot):
    T = robot.frame_pose(np.zeros(7), "iiwa_link_7")
    assert np.allclose(T[:3, 3], [0, 0, 1.261], atol=1e-12)
    assert np.allclose(robot.frame_pose(np.zeros(7), "flange")[:3, 3], [0, 0, 1.306], atol=1e-12)
    T_tcp = robot.frame_pose(np.zeros(7), "tcp")
    assert np.allclose(T_tcp[:3, 3], [0, 0, 1.461], atol=1e-12)
    assert np.allclose(T_tcp[:3, :3], T[:3, :3], atol=1e-12)  # tcp axes are link 7's


def test_limits_equal_published_ones(robot):
    pub = PUBLISHED_IIWA14_LIMITS_DEG
    assert np.allclose(robot.limits.upper, np.radians(pub["position"]), atol=1e-12)
    assert np.allclose(robot.limits.lower, -np.radians(pub["position"]), atol=1e-12)
    assert np.allclose(robot.limits.velocity, np.radians(pub["velocity"]), atol=1e-12)
    assert np.allclose(robot.limits.acceleration, [8.57, 8.57, 8.74, 11.36, 12.23, 15.72, 15.72])
    assert np.all(robot.limits.jerk > robot.limits.acceleration)
    # Pinocchio reads the same position and velocity limits from the URDF.
    assert np.allclose(robot.model.upperPositionLimit, robot.limits.upper)
    assert np.allclose(robot.model.velocityLimit, robot.limits.velocity)


def test_gripper_is_a_realistic_wsg50(robot):
    root = ET.parse(robot.description.urdf_path).getroot()
    fingers = [j for j in root.iter("joint") if j.get("name") in robot.description.finger_joints]
    assert len(fingers) == 2
    for joint in fingers:
        assert joint.get("type") == "prismatic"
        limit = joint.find("limit")
        assert float(limit.get("lower")) == 0.0 and float(limit.get("upper")) == pytest.approx(0.055)
    assert robot.finger_stroke == pytest.approx(0.110)
    gripper = tomllib.loads(robot.description.limits_path.read_text())["gripper"]
    assert 0.5 <= gripper["pad_friction"] <= 1.0


def test_collision_geometry_is_primitives_only():
    root = ET.parse(RobotDescription.load().urdf_path).getroot()
    shapes = [child.tag for geom in root.iter("geometry") for child in geom]
    assert shapes and set(shapes) <= {"box", "cylinder", "sphere"}
    for link in root.iter("link"):
        mass = link.find("inertial/mass")
        assert mass is not None and float(mass.get("value")) > 0, link.get("name")
        inertia = link.find("inertial/inertia")
        Ixx, Iyy, Izz = (float(inertia.get(k)) for k in ("ixx", "iyy", "izz"))
        assert Ixx + Iyy >= Izz and Iyy + Izz >= Ixx and Ixx + Izz >= Iyy, link.get("name")  # triangle inequality



def test_yourdfpy_reads_the_same_chain_and_the_finger_coupling(robot, rng):
    """A third URDF reader agrees, and sees the right finger as a mimic of the left one."""
    import yourdfpy

    urdf = yourdfpy.URDF.load(str(robot.description.urdf_path), load_meshes=False, build_scene_graph=True)
    assert urdf.actuated_joint_names == [*robot.description.arm_joints, "wsg_finger_left_joint"]
    for _ in range(20):
        q = robot.random_configuration(rng)
        urdf.update_cfg(np.append(q, 0.02))
        assert np.allclose(urdf.get_transform("tcp", "iiwa_link_0"), robot.frame_pose(q, "tcp"), atol=1e-9)
        left = urdf.get_transform("wsg_finger_left", "tcp")[:3, 3]
        right = urdf.get_transform("wsg_finger_right", "tcp")[:3, 3]
        assert left[1] - right[1] == pytest.approx(0.04)  # gap = q_left + q_right
