"""The recorder's derived Euler topics, and the Foxglove layout that plots a run's bag."""

import json

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from helpers.cli import REPO, finished_run
from metrics_recorder.derived import euler_message
from run_analysis.reader import load_run, messages
from quad_contract import cdr, topics

pytestmark = pytest.mark.graph  # reads a run of the graph

LAYOUT = REPO / "foxglove" / "quadsil_run.json"
TYPES = get_typestore(Stores.ROS2_JAZZY)


@pytest.fixture(scope="module")
def run_dir(runs_dir):
    return finished_run(runs_dir, "brown_a", "brown", "backstepping", "--duration", "3",
                        "--seed", "4")


def test_the_euler_topics_hold_every_step_of_the_state_and_the_reference(run_dir):
    run = load_run(run_dir)
    got = {t: [] for t in topics.DERIVED}
    for topic, t_ns, msg in messages(run_dir / "bag", list(topics.DERIVED)):
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        assert stamp == t_ns
        got[topic].append([msg.vector.x, msg.vector.y, msg.vector.z])
    assert np.array_equal(np.array(got[topics.EULER]), run.euler)
    assert np.array_equal(np.array(got[topics.REFERENCE_EULER]), run.reference[:, :3])
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["message_counts"][topics.EULER] == len(run.t)
    assert topics.EULER not in manifest["publishers"]   # written by the recorder, never sent


def test_the_euler_message_is_the_standard_vector3_stamped():
    state = cdr.encode_pose_stamped(3, 500, b"world", (0.0, 0.0, 1.0), (0.0, 0.0, 0.0998, 0.995))
    data = euler_message(topics.REFERENCE, state)
    msg = TYPES.deserialize_cdr(data, "geometry_msgs/msg/Vector3Stamped")
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (3, 500, "world")
    assert msg.vector.z == pytest.approx(0.2, abs=1e-3) and msg.vector.x == 0.0


def panel_paths():
    layout = json.loads(LAYOUT.read_text())
    return [path["value"] for panel in layout["configById"].values() for path in panel["paths"]]


def leaves(node):
    return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])


def test_the_layout_places_every_panel_once():
    layout = json.loads(LAYOUT.read_text())
    assert sorted(leaves(layout["layout"])) == sorted(layout["configById"])


@pytest.fixture(scope="module")
def gusty_run_dir(runs_dir):
    """A run with a disturbance set: its bag has /quad/wind and /quad/external_wrench."""
    return finished_run(runs_dir, "gusty", "none", "pid", "--duration", "1",
                        "-p", "quad_plant:drag_translational=[0.3,0.3,0.3]",
                        "-p", "quad_plant:gust_times=[0.2]",
                        "-p", "quad_plant:gust_velocity=[1.0,0.0,0.0]")


def test_every_path_of_the_layout_is_a_number_in_a_run_bag(run_dir, gusty_run_dir):
    """The disturbances' panels in a bag that has them, every other panel in any bag."""
    first, gusty = {}, {}
    for topic, _, msg in messages(run_dir / "bag"):
        first.setdefault(topic, msg)
    for topic, _, msg in messages(gusty_run_dir / "bag", list(topics.DISTURBANCE_TOPICS)):
        gusty.setdefault(topic, msg)
    assert set(gusty) == set(topics.DISTURBANCE_TOPICS) and not set(gusty) & set(first)
    first.update(gusty)
    for path in panel_paths():
        topic, _, fields = path.partition(".")
        assert topic in first, path
        value = first[topic]
        for field in fields.split("."):
            name, _, index = field.partition("[")  # velocity[2]: an array's element
            value = getattr(value, name)
            value = value[int(index.rstrip("]"))] if index else value
        assert isinstance(value, float), path


def test_the_layout_shows_the_rotor_speeds_and_the_torque_noise():
    """Its panels had no rotor speeds and no torque noise (issue 26)."""
    paths = panel_paths()
    assert [p for p in paths if p.startswith(topics.ROTOR_SPEEDS)] == [
        f"{topics.ROTOR_SPEEDS}.velocity[{i}]" for i in range(4)]
    assert [p for p in paths if p.startswith(f"{topics.WRENCH_NOISE}.wrench.torque")] == [
        f"{topics.WRENCH_NOISE}.wrench.torque.{a}" for a in "xyz"]


@pytest.mark.parametrize("name, args", [
    ("brown_a", ("brown", "backstepping", "--duration", "3", "--seed", "4")),
    ("fast_twin_wallclock", ("pink", "pid", "--duration", "2", "--clock", "wallclock")),
    ("fast_twin_sensor", ("white", "lyapunov", "--duration", "2",
                          "-p", "noise_injector:injection=both")),
])
def test_the_fast_reader_agrees_with_rosbags_on_every_array(runs_dir, name, args):
    run_dir = finished_run(runs_dir, name, *args)
    fast, plain = load_run(run_dir), load_run(run_dir, fast=False)
    for field in ("t", "position", "velocity", "euler", "reference", "command", "noise",
                  "applied", "rotor_speeds"):
        assert np.array_equal(getattr(fast, field), getattr(plain, field), equal_nan=True), field


def test_the_fast_reader_refuses_a_bag_folder_without_its_file(runs_dir, tmp_path):
    import shutil
    from quad_contract.integrity import BagDamaged
    copy = tmp_path / "run"
    shutil.copytree(finished_run(runs_dir, "brown_a", "brown", "backstepping", "--duration",
                                 "3", "--seed", "4"), copy)
    (copy / "bag" / "bag.mcap").unlink()
    with pytest.raises(BagDamaged, match="no MCAP file"):
        load_run(copy)
