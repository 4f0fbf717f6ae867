"""The robot description: it loads in Pinocchio and PyBullet, both agree, and its limits are KUKA's."""

import tomllib
import xml.etree.ElementTree as ET

import numpy as np
import pybullet as p
import pybullet_data
import pytest

from flipopt.errors import RobotDescriptionError, UnknownNameError
from flipopt.robot.model import RobotDescription, RobotModel

PUBLISHED_IIWA14_LIMITS_DEG = {
    "position": (170, 120, 170, 120, 170, 120, 175),
    "velocity": (85, 85, 100, 75, 130, 135, 135),
}
"""KUKA's published iiwa 14 R820 limits [deg, deg/s]: the reference the robot description is tested against."""

FRANKA_PUBLISHED = {  # Franka's "limits in the joint space" (FCI documentation), joints 1-7
    "lower": (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973),  # rad
    "upper": (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973),  # rad
    "velocity": (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61),  # rad/s
    "acceleration": (15, 7.5, 10, 12.5, 15, 20, 20),  # rad/s^2
    "jerk": (7500, 3750, 5000, 6250, 7500, 10000, 10000),  # rad/s^3
}
"""The Panda's published limits: what robots/panda must carry, each number checked against the model."""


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
    gripper = tomllib.loads(robot.description.toml_path.read_text())["gripper"]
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


# ----- robot.toml --------------------------------------------------------------------------------------


@pytest.fixture
def own_copy(tmp_path):
    """A copy of the iiwa's description under another name, in a folder of its own (a user's robot)."""
    source = RobotDescription.load()
    folder = tmp_path / "my_iiwa"
    folder.mkdir()
    (folder / source.urdf_path.name).write_bytes(source.urdf_path.read_bytes())
    text = source.toml_path.read_text().replace('name = "iiwa14_wsg50"', 'name = "my_iiwa"', 1)
    (folder / "robot.toml").write_text(text)
    return folder


def test_a_description_loads_by_name_and_by_path_with_the_same_robot(own_copy, rng):
    default = RobotDescription.load("iiwa14_wsg50")
    for where in (own_copy, own_copy / "robot.toml", str(own_copy)):
        mine = RobotDescription.load(where)
        assert mine.name == "my_iiwa" and mine.toml_path == own_copy / "robot.toml"
        assert mine.arm_joints == default.arm_joints and mine.home_q == default.home_q
    a, b = RobotModel(default), RobotModel(RobotDescription.load(own_copy))
    for _ in range(5):
        q = a.random_configuration(rng)
        np.testing.assert_array_equal(a.frame_pose(q, default.tcp_frame), b.frame_pose(q, default.tcp_frame))


@pytest.mark.parametrize(("edit", "message"), [
    (('joints = ["iiwa_joint_1"', 'joints_ = ["iiwa_joint_1"'), r"\[arm\] joints is missing"),
    (('home_rad = [0.0, 0.2, 0.0, -1.5, 0.0, 1.4, 0.0]', 'home_rad = [0.0, 0.2]'),
     r"\[arm\] home_rad must be 7 finite joint angles"),
    (('payload_kg = 14.0', 'payload_kg = "heavy"'), r"\[arm\] payload_kg must be a positive number"),
    (('urdf = "iiwa14_wsg50.urdf"', 'urdf = "nowhere.urdf"'), r"urdf = 'nowhere.urdf' names no file"),
    (('finger_joints = ["wsg_finger_left_joint", "wsg_finger_right_joint"]', 'finger_joints = ["a"]'),
     r"finger_joints must name 2 prismatic joints"),
    (('name = "my_iiwa"', 'name = '), r"cannot read robot description"),
])
def test_a_malformed_description_names_the_file_and_the_key(own_copy, edit, message):
    path = own_copy / "robot.toml"
    text = path.read_text()
    assert edit[0] in text
    path.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(RobotDescriptionError, match=message) as refused:
        RobotDescription.load(own_copy)
    assert str(path) in str(refused.value)


@pytest.mark.parametrize(("edit", "message"), [
    (('perception_rad = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]', 'perception_rad = [0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0]'),
     "perception_rad .* lies outside the URDF's joint position limits"),
    (('tcp_frame = "tcp"', 'tcp_frame = "tool0"'), "tool0"),
])
def test_a_description_the_urdf_contradicts_is_refused_when_the_model_is_built(own_copy, edit, message):
    path = own_copy / "robot.toml"
    path.write_text(path.read_text().replace(edit[0], edit[1], 1))
    with pytest.raises((RobotDescriptionError, UnknownNameError), match=message):
        RobotModel(RobotDescription.load(own_copy))


def test_a_robot_that_does_not_exist_is_refused_with_what_does():
    with pytest.raises(RobotDescriptionError, match="available: iiwa14_wsg50"):
        RobotDescription.load("no_such_robot")


def test_the_code_names_no_robot_s_joints_frames_or_postures():
    """Every robot's names live in its description: no string in flipopt's code (docstrings aside) names
    a joint, link or frame of a robot in robots/."""
    import ast
    from pathlib import Path

    import flipopt
    from flipopt.resources import data_dir

    names: set[str] = set()
    for urdf in data_dir("robots").glob("*/*.urdf"):
        root = ET.parse(urdf).getroot()
        names |= {e.get("name") for e in (*root.iter("link"), *root.iter("joint"))}
    names.discard(None)
    found = []
    for path in Path(flipopt.__file__).parent.rglob("*.py"):
        tree = ast.parse(path.read_text())
        documentation = {id(n.value) for n in ast.walk(tree) if isinstance(n, ast.Expr)}
        documentation |= {id(v) for n in ast.walk(tree) if isinstance(n, ast.JoinedStr) for v in n.values}  # text
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in documentation:
                found += [f"{path.name}:{node.lineno}: {name}" for name in names
                          if name in node.value.replace(" ", "").split(",") or node.value == name]
    assert found == []


def test_the_panda_carries_frankas_published_limits_and_its_hand():
    panda = RobotModel(RobotDescription.load("panda"))
    for name, published in FRANKA_PUBLISHED.items():
        np.testing.assert_allclose(getattr(panda.limits, name), published, rtol=0, atol=1e-12, err_msg=name)
    assert panda.finger_stroke == pytest.approx(0.08)  # the Franka Hand: 80 mm
    home = panda.frame_pose(panda.description.home_q, panda.description.tcp_frame)
    assert home[:3, 2] == pytest.approx([0, 0, -1], abs=1e-6)  # the ready posture points the tool down
