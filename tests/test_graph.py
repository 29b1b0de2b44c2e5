"""The real multi-process graph: run the CLI, then assert on what landed in the bag."""

import json

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader

from helpers.cli import finished_run, run_cli
from helpers.processes import processes_mentioning
from run_analysis.reader import load_run, messages, raw_messages
from quad_controllers.laws import LAWS
from quad_contract.vehicle import quad_params
from quad_contract.references import StepSchedule
from quad_contract import topics
from quadsil.scenario.files import SHARED, build
from quadsil.engines.closed_loop import simulate
from quad_contract.params import resolve

pytestmark = pytest.mark.graph  # starts ROS processes or the CLI

DURATION = 6.0
PERIOD = 0.01
STEPS = round(DURATION / PERIOD) + 1


@pytest.fixture(scope="module")
def clean_run(runs_dir):
    return finished_run(runs_dir, "clean", "none", "backstepping", "--duration", str(DURATION))


def test_cli_prints_the_bag_path_and_writes_a_closed_bag(runs_dir):
    out = runs_dir / "cli"
    result = run_cli("none", "backstepping", "--duration", "1", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert f"bag: {out / 'bag'}" in result.stdout
    assert (out / "bag" / "metadata.yaml").is_file()
    assert json.loads((out / "manifest.json").read_text())["status"] == "finished"
    assert not processes_mentioning(str(out))


def test_bag_holds_every_contract_topic_with_its_type(clean_run):
    meta = yaml.safe_load((clean_run / "bag" / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    recorded = {t["topic_metadata"]["name"]: t["topic_metadata"]["type"]
                for t in info["topics_with_message_count"]}
    derived = {t: msgtype for t, (_, msgtype) in topics.DERIVED.items()}
    assert recorded == {**{t: topics.TYPES[t] for t in topics.BASE_TOPICS}, **derived}
    assert info["duration"]["nanoseconds"] == round(DURATION * 1e9)


def test_bag_is_readable_by_a_plain_mcap_reader(clean_run):
    [mcap_file] = (clean_run / "bag").glob("*.mcap")
    with open(mcap_file, "rb") as f:
        counts = {}
        for _, channel, _ in make_reader(f).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    assert counts[topics.STATE] == STEPS
    assert set(counts) == set(topics.BASE_TOPICS) | set(topics.DERIVED)


def test_one_message_per_step_on_every_lockstep_topic_and_duration_matches(clean_run):
    stamps = {t: [] for t in topics.LOCKSTEP_TOPICS}
    for topic, t_ns, _ in messages(clean_run / "bag", list(topics.LOCKSTEP_TOPICS)):
        stamps[topic].append(t_ns)
    expected = [k * 10_000_000 for k in range(STEPS)]
    for topic, seq in stamps.items():
        assert sorted(seq) == expected, topic
    [status] = [m for t, _, m in messages(clean_run / "bag", [topics.RUN_STATUS])]
    assert status.message == topics.STATUS_FINISHED


def test_every_command_carries_the_stamp_of_the_state_it_answers(clean_run):
    header_stamps = {t: set() for t in (topics.STATE, topics.WRENCH_COMMAND,
                                        topics.WRENCH_APPLIED)}
    for topic, t_ns, msg in messages(clean_run / "bag", list(header_stamps)):
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        assert stamp == t_ns
        header_stamps[topic].add(stamp)
    assert header_stamps[topics.WRENCH_COMMAND] == header_stamps[topics.STATE]
    assert header_stamps[topics.WRENCH_APPLIED] == header_stamps[topics.STATE]


def test_attitude_and_altitude_converge_without_noise(clean_run):
    """Inside the paper's 2 % settling band of each step for the whole last second."""
    run = load_run(clean_run)
    late = run.t >= DURATION - 1.0
    for axis in ("roll", "pitch", "yaw", "altitude"):
        response, reference = run.axis(axis)
        step = reference[-1] - reference[0]
        assert np.max(np.abs(response[late] - reference[late])) < 0.02 * abs(step), axis
    assert np.all(run.noise == 0.0)


def test_graph_reproduces_the_core_closed_loop(clean_run):
    """The ROS graph adds transport, not dynamics: same trajectory as the pure loop."""
    s = build("none", "backstepping", {SHARED: {"duration": DURATION}})
    plant, ctrl = topics.PLANT_NODE, topics.CONTROLLER_NODE
    law_cls = LAWS["backstepping"]
    gains = resolve(law_cls.PARAMS, {k: s.value(ctrl, k) for k in
                                     (p.name for p in law_cls.PARAMS)})
    vehicle = quad_params({k: s.value(plant, k) for k in
                           ("mass", "gravity", "arm_length", "thrust_coeff", "drag_coeff",
                            "inertia_x", "inertia_y", "inertia_z", "rotor_inertia",
                            "max_rotor_speed", "max_torque")})
    schedule = StepSchedule(*(s.value(plant, f"reference_{n}")
                              for n in ("times", "roll", "pitch", "yaw", "altitude")))
    expected = simulate(law_cls(gains, vehicle), schedule, vehicle, DURATION)
    run = load_run(clean_run)
    assert run.position == pytest.approx(expected.states[:, 0:3], abs=1e-9)
    assert run.euler == pytest.approx(expected.states[:, 6:9], abs=1e-9)
    assert run.command == pytest.approx(expected.commands, rel=1e-9, abs=1e-9)


def test_same_scenario_and_seed_give_identical_bag_payloads(runs_dir):
    a = finished_run(runs_dir, "brown_a", "brown", "backstepping", "--duration", "3",
                     "--seed", "4")
    b = finished_run(runs_dir, "brown_b", "brown", "backstepping", "--duration", "3",
                     "--seed", "4")
    payload_a, payload_b = raw_messages(a / "bag"), raw_messages(b / "bag")
    assert payload_a.keys() == payload_b.keys()
    for topic in payload_a:
        assert payload_a[topic] == payload_b[topic], topic
    assert np.any(load_run(a).noise != 0.0)


def test_the_manifest_s_labels_are_what_the_nodes_loaded(runs_dir):
    """noise, controller, seed, duration and clock, from each node's own log line."""
    from quadsil.scenario import labels

    run = finished_run(runs_dir, "brown_a", "brown", "backstepping", "--duration", "3",
                       "--seed", "4")
    m = json.loads((run / "manifest.json").read_text())
    loaded = labels.loaded(run / "logs")
    assert loaded == {"noise": "brown", "seed": 4, "duration_s": 3.0, "clock_mode": "lockstep",
                      "controller": "backstepping"}
    assert {k: m[k] for k in loaded} == loaded and labels.mismatch(m, loaded) == ""
