"""Controllers as ROS users write them, each in its own process, through the real CLI.

Every controller here is an example written against docs/interfaces.md only: a
default-QoS node answering each state (lockstep), a timer on /clock (stepped), a timer
on the wall clock (wallclock), and a PX4-style offboard node behind the PX4 adapter,
once answering each odometry and once on its own 100 Hz timer.
"""

import json
import signal

import numpy as np
import pytest

from helpers.cli import HOVER, QUICK_DRAIN, Run, refuse_here, run_cli
from helpers.processes import processes_mentioning, start_in_domain, stop
from run_analysis.reader import load_run, messages, raw_messages
from quad_contract import topics

pytestmark = pytest.mark.graph  # starts ROS processes or the CLI

DURATION = "6"


def run_with(tmp_path, controllers, *args, duration=DURATION):
    """Run the CLI with CONTROLLER external and the given user processes; all must end."""
    out = tmp_path / "run"
    run = Run(out, *args, "--duration", duration, "--wait", "60")
    run.wait_for("waiting up to")
    procs = [start_in_domain(out, *argv) for argv in controllers]
    try:
        code, err = run.finish(timeout=120)
        ends = [p.wait(timeout=30) for p in procs]   # each exits when the run ends
    finally:
        for p in procs:
            stop(p)
    assert not processes_mentioning(str(out))
    return out, code, err, ends, run


def assert_altitude_reached(out):
    data = load_run(out)
    assert len(data.t) == int(float(DURATION) * 100) + 1
    z, ref = data.axis("altitude")
    assert abs(z[-1] - 1.0) < 0.1, z[-1]
    return data


def manifest(out):
    return json.loads((out / "manifest.json").read_text())


def step_timing(out) -> dict[str, list[float]]:
    """Each step's /quad/step_timing from the bag: name -> one value per step."""
    rows = [msg.position for _, _, msg in messages(out / "bag", [topics.STEP_TIMING])]
    return {name: [float(row[i]) for row in rows]
            for i, name in enumerate(topics.STEP_TIMING_NAMES)}


def stale_steps(out) -> list[int]:
    """The steps that held the last command because nothing new came (from the bag)."""
    return [k for k, stale in enumerate(step_timing(out)["stale"]) if stale]


def flown(tmp_path, controllers, *args):
    """A run that must finish, every controller ending by itself, the altitude reached.

    Returns the run folder, its arrays, the manifest's timing block and the CLI's output.
    """
    return finished(run_with(tmp_path, controllers, *args))


def finished(ran):
    """flown's checks on what run_with returned."""
    out, code, err, ends, run = ran
    assert code == 0, err
    assert ends == [0] * len(ends)
    data = assert_altitude_reached(out)
    return out, data, manifest(out)["timing"], run.stdout_rest


def test_default_qos_node_answering_each_state_runs_in_lockstep(tmp_path):
    """The example implements the paper's backstepping: in lockstep its run is the
    built-in law's, which simulate computes without ROS, sample for sample."""
    _, data, timing, printed = flown(tmp_path, [["examples/external_controller.py"]],
                                     "white", "external")
    import quadsil
    reference = quadsil.simulate("white", "backstepping", duration=float(DURATION), seed=0)
    assert np.array_equal(data.t, reference.t)
    assert np.allclose(data.position, reference.position, rtol=0, atol=1e-9)
    assert np.allclose(data.euler, reference.euler, rtol=0, atol=1e-9)
    assert timing == {"clock_mode": "lockstep", "steps": 601, "commands_received": 601,
                      "stale_steps": 0, "commands_refused": 0, "commands_ignored": 0}
    assert "timing: lockstep, 601 steps" in printed


@pytest.fixture(scope="module")
def stepped_timer_runs(tmp_path_factory):
    """The timer node on /clock (stepped), flown twice with one seed: what the two tests
    below assert is of the same run (one flight fewer).

    Stepped mode gives the same bag twice when every command comes within command_wait;
    at its default (0.25 s) a CI machine under a full suite once held one command past it,
    and that run's trajectory parted from the other's. 2 s puts the condition out of a
    load spike's reach; step 0 waits all of it (the timer's first tick is one period on).
    """
    root = tmp_path_factory.mktemp("stepped")
    timer = ["examples/timer_controller.py", "--ros-args", "-p", "use_sim_time:=true"]
    return [run_with(root / name, [timer], "pink", "external", "--clock", "stepped",
                     "--seed", "3", "-p", f"{topics.PLANT_NODE}:command_wait=2.0")
            for name in ("first", "second")]


def test_timer_node_on_sim_time_steps_one_period_per_command(stepped_timer_runs):
    out, _, timing, printed = finished(stepped_timer_runs[0])
    # Its first tick is at /clock 0.01 s, so step 0 waits out command_wait; then one
    # command per period.
    assert timing["clock_mode"] == "stepped" and timing["steps"] == 601
    assert 1 <= timing["stale_steps"] < 0.05 * 601
    assert timing["commands_received"] >= 601 - timing["stale_steps"]
    bag = raw_messages(out / "bag")
    assert len(bag[topics.STEP_TIMING]) == 601
    assert "timing: stepped, 601 steps" in printed


def test_timer_node_on_sim_time_gives_the_same_bag_twice(stepped_timer_runs):
    bags = []
    for out, code, err, _, _ in stepped_timer_runs:
        assert code == 0, err
        # The condition of the promise, checked first so that a failure names it: only
        # step 0 waited out command_wait.
        assert stale_steps(out) == [0], out
        bags.append(raw_messages(out / "bag"))
    assert bags[0].keys() == bags[1].keys()
    for topic in bags[0]:
        assert bags[0][topic] == bags[1][topic], topic


# `alone` (helpers/scheduling.py): a wall-clock closed loop flies only as well as its controller
# gets the CPU. It asks no bound of the command age, only that at most half the steps are
# stale; beside a lockstep run or two CPU hogs it passed 7 times in 7, but in full suites
# beside the batch engine's campaigns (two jobs each) its vehicle diverged at t = 1.7 s
# twice in two (it passes alone).
@pytest.mark.alone
def test_wall_clock_node_at_100_hz_runs_paced_with_its_timing_recorded(tmp_path):
    out, _, timing, printed = flown(tmp_path, [["examples/timer_controller.py"]],
                                    "white", "external", "--clock", "wallclock")
    assert timing["clock_mode"] == "wallclock" and timing["steps"] == 601
    assert timing["stale_steps"] <= 0.5 * 601               # the default limit
    assert 0 <= timing["command_age_mean_s"] <= timing["command_age_max_s"]
    assert timing["lateness_p50_s"] <= timing["lateness_p99_s"] <= timing["lateness_max_s"]
    # The summary is what the bag holds step by step. How fresh the commands were is the
    # machine's: alone, under 0.1 s; with a Dask cluster still up, 0.25 s once.
    rows = step_timing(out)
    ages = [a for a in rows["command_age"] if a == a]   # nan: no command yet
    assert len(rows["stale"]) == 601 and sum(rows["stale"]) == timing["stale_steps"]
    assert timing["command_age_max_s"] == pytest.approx(max(ages), rel=1e-5)
    assert timing["command_age_mean_s"] == pytest.approx(sum(ages) / len(ages), rel=1e-5)
    assert timing["lateness_max_s"] == pytest.approx(max(rows["lateness"]), rel=1e-5)
    line = [ln for ln in printed.splitlines() if ln.startswith("timing: wallclock")]
    assert line and "lateness p50" in line[0]


# On the wall clock with another worker's runs beside it, this 20 Hz node's roll diverged
# on the paper's steps at t = 4.72 s in CI (|roll| 1.58 rad; alone, it stays within
# 0.12 rad to the end), and once even alone (today's machine). It hovers: what is
# tested is the verdict on its stale steps, not how it flies them, and it need not run
# alone (passed beside two CPU hogs or a lockstep run, 10 times in 10). Its verdict does
# not depend on the length (4 of 5 steps stale at 20 Hz): 3 s of wall time, not 6.
def test_slow_wall_clock_node_ends_the_run_stale_not_finished(tmp_path):
    out, code, err, ends, run = run_with(
        tmp_path, [["examples/timer_controller.py", "--ros-args", "-p", "rate_hz:=20.0"]],
        "none", "external", "--clock", "wallclock", *HOVER, duration="3")
    assert code == 1
    m = manifest(out)
    assert m["status"] == "stale"
    assert m["timing"]["steps"] == 301 and m["timing"]["stale_steps"] > 0.5 * 301
    assert "run stale:" in err and "limit 50 %" in err


def test_wall_clock_controller_that_stops_ends_the_run_naming_the_topic(tmp_path):
    out = tmp_path / "run"
    run = Run(out, "none", "external", "--clock", "wallclock", "--duration", "60",
              "-p", "quad_plant:lockstep_timeout=2", *QUICK_DRAIN)
    run.wait_for("waiting up to")
    controller = start_in_domain(out, "examples/timer_controller.py")
    try:
        run.wait_for("stepping (")
        controller.send_signal(signal.SIGKILL)
        code, err = run.finish(timeout=60)
    finally:
        stop(controller)
    assert code == 1
    assert "no new command for 2 s of wall time" in err and "/quad/wrench_command" in err
    assert manifest(out)["status"] == "failed"
    assert raw_messages(out / "bag")[topics.STATE]            # the bag is readable
    assert not processes_mentioning(str(out))


def test_qos_that_can_never_match_is_reported_before_stepping(tmp_path):
    out = tmp_path / "run"
    run = Run(out, "none", "external", "--wait", "30")
    run.wait_for("waiting up to")
    reader = start_in_domain(out, "tests/deadline_reader.py")
    try:
        code, err = run.finish(timeout=60)
    finally:
        stop(reader)
    assert code == 1
    [line] = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert "QoS mismatch on /quad/state" in line
    assert "quad_plant publishes RELIABLE + TRANSIENT_LOCAL" in line
    assert "deadline_reader subscribes" in line and "deadline" in line
    assert "stepping" not in run.stdout_rest
    assert not processes_mentioning(str(out))


def test_non_finite_commands_are_refused_counted_and_never_applied(tmp_path):
    out = tmp_path / "run"
    result = run_cli("none", "tests.nan_law:NaNLaw", "--duration", "2", *QUICK_DRAIN,
                     "--out", str(out), timeout=60)
    assert result.returncode == 1
    m = manifest(out)
    assert m["status"] == "failed" and m["timing"]["commands_refused"] >= 1
    # said as it is, at once (it said "no command for t = 0.000 s" after the timeout)
    assert "the command for t = 0.000 s was refused as non-finite" in result.stderr
    states = raw_messages(out / "bag")[topics.STATE]
    assert len(states) == 1                                   # the plant never stepped


@pytest.mark.parametrize("args, message", [
    (("--clock", "fast"), "invalid choice: 'fast' (choose from 'lockstep', 'stepped', 'wallclock')"),
    (("--clock", "wallclock", "--real-time-factor", "nan"), "real_time_factor: expected a number > 0"),
    (("--clock", "wallclock", "--real-time-factor", "inf"), "real_time_factor: expected a number > 0"),
    (("--clock", "wallclock", "--real-time-factor", "0"), "real_time_factor: expected a number > 0"),
    (("--clock", "wallclock", "--real-time-factor", "-1"), "real_time_factor: expected a number > 0"),
    (("--real-time-factor", "2"), "--real-time-factor 2: only with --clock wallclock"),
    (("-p", "quad_plant:clock_mode=stepped"), "quad_plant:clock_mode names the run; give it "
                                              "as --clock"),
])
def test_bad_clock_input_is_one_line_exit_2_and_nothing_starts(tmp_path, args, message):
    out = tmp_path / "run"
    result = refuse_here("none", "pid", "--out", str(out), *args)
    assert result.returncode == 2
    [line] = result.stderr.strip().splitlines()
    assert message in line
    assert not out.exists()
