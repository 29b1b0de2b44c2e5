"""The clock modes' rules and the recorder's status rules, driven with no ROS.

Wall times are plain numbers here: every case is an exact schedule worked out by hand.
"""

import math

import pytest

from quad_contract import status
from quad_contract.stepping import (ACCEPTED, IGNORED, NO_COMMAND, REFUSED, Lockstep, RecorderWindow,
                                 recorder_report,
                                 SteppedSimTime, TimingSummary, WallPaced, make_rule, percentile)
from quad_contract import topics
from quadsil.graph.topology import Edge, unmatched
P = 10_000_000  # ns, a 100 Hz control period
U = (6.4, 0.01, 0.02, 0.03)
V = (6.5, 0.0, 0.0, 0.0)


def test_lockstep_accepts_only_the_current_stamp_once_and_steps_on_it():
    rule = Lockstep(period_ns=P, timeout=10.0)
    rule.start(0.0)
    assert rule.due(0.0) == 0
    assert rule.offer(P, U, 0.1) == IGNORED           # next step's stamp
    assert rule.offer(0, U, 0.1) == ACCEPTED
    assert rule.offer(0, V, 0.1) == IGNORED           # a second command for the same step
    assert rule.due(0.1) == 1
    assert rule.apply(0.1)[0] == U
    assert (rule.k, rule.due(0.1)) == (1, 0)
    assert rule.offer(0, U, 0.2) == IGNORED           # the old step's stamp
    assert (rule.totals.commands_received, rule.totals.commands_ignored) == (1, 3)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_every_mode_refuses_and_counts_a_non_finite_command(bad):
    for rule in (Lockstep(P, 10.0), SteppedSimTime(P, 10.0, 0.25),
                 WallPaced(P, 10.0, 1.0)):
        rule.start(0.0)
        assert rule.offer(0, (6.4, 0.0, bad, 0.0), 0.001) == REFUSED
        assert rule.totals.commands_refused == 1
        assert rule.totals.commands_received == 0
        assert rule.newest is None if hasattr(rule, "newest") else rule.held is None


def test_lockstep_names_a_refused_command_for_the_current_step_at_once():
    rule = Lockstep(period_ns=P, timeout=10.0)
    rule.start(0.0)
    assert rule.offer(P, (math.nan, 0.0, 0.0, 0.0), 0.001) == REFUSED   # not this step's
    assert rule.silence(0.002) == ""
    assert rule.offer(0, (math.nan, 0.0, 0.0, 0.0), 0.003) == REFUSED
    assert rule.silence(0.004) == ("failed: the command for t = 0.000 s was refused as "
                                   "non-finite (nan, 0, 0, 0); lockstep takes one command per "
                                   "state")


def test_lockstep_silence_names_the_step_after_the_timeout():
    rule = Lockstep(period_ns=P, timeout=2.0)
    rule.start(5.0)
    assert rule.silence(7.0) == ""
    assert rule.silence(7.01) == "failed: no command for t = 0.000 s within 2 s"


def test_stepped_steps_on_a_command_after_the_state_else_after_the_wait_holding_the_last():
    rule = SteppedSimTime(period_ns=P, timeout=10.0, command_wait=0.25)
    rule.start(100.0)
    assert rule.due(100.2) == 0                       # waiting, within command_wait
    assert rule.due(100.25) == 1                      # waited long enough: step 0 is stale
    u, row = rule.apply(100.25)
    assert u == NO_COMMAND and row.stale and math.isnan(row.command_age)
    assert rule.offer(999, U, 100.26) == ACCEPTED     # any stamp will do
    assert rule.due(100.26) == 1
    u, row = rule.apply(100.26)
    assert u == U and not row.stale and row.command_age == 0.0 and row.commands_received == 1
    assert rule.due(100.30) == 0
    u, row = rule.apply(100.51)                       # no new command: U is held one more step
    assert u == U and row.stale and row.command_age == pytest.approx(0.01)
    assert (rule.k, rule.totals.stale_steps, rule.totals.steps) == (3, 2, 3)


def test_stepped_silence_counts_from_the_last_command_not_from_each_state():
    rule = SteppedSimTime(period_ns=P, timeout=1.0, command_wait=0.25)
    rule.start(0.0)
    rule.offer(0, U, 0.5)
    assert rule.silence(1.5) == ""
    assert "no new command for 1 s of wall time" in rule.silence(1.51)
    assert "/quad/wrench_command" in rule.silence(1.51)


def test_wallclock_schedule_latch_age_lateness_and_overruns():
    rule = WallPaced(period_ns=P, timeout=10.0, real_time_factor=2.0)
    rule.start(0.0)                                   # a step lasts 5 ms of wall time
    assert rule.period_wall == pytest.approx(0.005)
    assert rule.due(0.0049) == 0
    assert rule.due(0.005) == 1
    rule.offer(0, U, 0.002)                           # arrives during step 0 (sim 4 ms)
    u, row = rule.apply(0.005)
    # Step 0 applied what was held when it began: nothing. U is latched for step 1.
    assert u == NO_COMMAND and row.stale and row.lateness == pytest.approx(0.0)
    u, row = rule.apply(0.0101)                       # step 1 began on time, ended 0.1 ms late
    assert u == U and not row.stale and row.commands_received == 1
    assert row.command_age == pytest.approx(0.010 - 0.004)   # sim s from arrival to step 1
    assert row.lateness == pytest.approx(0.0001)
    assert rule.due(0.0251) == 3                      # steps 2, 3, 4 are all due: catching up
    _, row = rule.apply(0.0251)
    assert row.stale and row.lateness == pytest.approx(0.0101) and rule.totals.overruns == 1


def test_wallclock_never_applies_a_command_before_it_arrived():
    rule = WallPaced(period_ns=P, timeout=10.0, real_time_factor=1.0)
    rule.start(0.0)
    applied = []
    for k in range(1, 6):
        if k == 3:
            rule.offer(0, U, 0.0255)                  # arrives in the middle of step 2
        applied.append(rule.apply(k * 0.01)[0])
    assert applied == [NO_COMMAND, NO_COMMAND, NO_COMMAND, U, U]


def test_stale_fraction_verdict_and_the_summary_values():
    rule = SteppedSimTime(period_ns=P, timeout=10.0, command_wait=0.1)
    rule.start(0.0)
    rule.offer(0, U, 0.01)
    rule.apply(0.01)
    rule.apply(0.2)
    rule.apply(0.4)
    assert rule.totals.stale_fraction == pytest.approx(2 / 3)
    assert rule.end_message(0.7) == ""
    assert rule.end_message(0.5) == ("stale: 2 of 3 steps (66.7 %) had no new command "
                                     "(limit 50 %)")
    values = rule.totals.as_values()
    assert values["stale_steps"] == "2" and values["commands_received"] == "1"
    assert float(values["command_age_max_s"]) == pytest.approx(0.02)


def test_percentile_is_nearest_rank():
    assert percentile([1.0, 2.0, 3.0, 4.0], 50) == 2.0
    assert percentile([1.0, 2.0, 3.0, 4.0], 99) == 4.0
    assert math.isnan(percentile([], 50))
    assert TimingSummary().as_values()["lateness_max_s"] == "nan"


def test_make_rule_refuses_an_unknown_mode():
    with pytest.raises(ValueError, match="valid: lockstep, stepped, wallclock"):
        make_rule("fast", P, 1.0)


# --- the recorder's status (quad_contract/status.py) -----------------------------

RECORDED = [topics.CLOCK, topics.STATE, topics.REFERENCE, topics.WRENCH_COMMAND,
            topics.WRENCH_NOISE, topics.WRENCH_APPLIED, topics.ROTOR_SPEEDS, topics.RUN_STATUS]


def report(message="finished", ok=True, steps=501, **values):
    return status.EndReport.from_values(ok, message, {"steps": str(steps),
                                                      "sim_time_ns": str((steps - 1) * P),
                                                      **{k: str(v) for k, v in values.items()}})


def test_lockstep_expects_every_topic_once_per_step():
    expected = status.expected_counts(report(), RECORDED, "lockstep")
    assert expected == {t: 501 for t in RECORDED if t != topics.RUN_STATUS}
    counts = dict(expected)
    assert status.complete(counts, expected)
    counts[topics.WRENCH_NOISE] -= 1
    assert not status.complete(counts, expected)


def test_held_modes_expect_per_step_topics_and_one_answer_per_command():
    end = report(commands_received=400, commands_refused=3)
    expected = status.expected_counts(end, RECORDED + [topics.STEP_TIMING], "wallclock")
    assert expected[topics.STATE] == expected[topics.STEP_TIMING] == 501
    assert expected[topics.WRENCH_APPLIED] == expected[topics.WRENCH_NOISE] == 403
    # The controller's last command must be in the bag too, not only its answer.
    assert expected[topics.WRENCH_COMMAND] == 403


@pytest.mark.parametrize("message, ok, complete, expected", [
    ("finished", True, True, "finished"),
    ("finished", True, False, "incomplete"),
    ("failed: no command", False, True, "failed"),
    ("diverged at t = 3 s", False, True, "diverged"),
    ("stale: 300 of 501 steps", False, True, "stale"),
])
def test_run_status(message, ok, complete, expected):
    assert status.run_status(report(message, ok), complete) == expected


def test_silent_node_is_the_first_link_behind_the_state():
    counts = {topics.STATE: 10, topics.WRENCH_COMMAND: 10, topics.WRENCH_APPLIED: 9}
    assert status.silent_node(counts, 9 * P) == (
        "silent: noise_injector (no /quad/wrench_applied for the state at t = 0.090 s)")
    counts[topics.WRENCH_COMMAND] = 9
    assert status.silent_node(counts, 9 * P).startswith("silent: controller")
    assert status.silent_node({topics.STATE: 3, topics.WRENCH_COMMAND: 3}, 2 * P) == ""


def test_timing_summary_and_line():
    end = report(commands_received=480, stale_steps=21, command_age_mean_s="0.004",
                 command_age_max_s="nan", overruns=0, lateness_p50_s="0.0002",
                 lateness_p99_s="0.001", lateness_max_s="0.003")
    timing = status.timing_summary(end, "wallclock")
    assert timing["command_age_max_s"] is None        # JSON null, not NaN
    assert timing["stale_steps"] == 21 and timing["steps"] == 501
    line = status.timing_line(timing)
    assert line.startswith("timing: wallclock, 501 steps, 480 commands, 21 stale (4.2 %)")
    assert "age mean 4.00 ms max - ms" in line and "lateness p50 0.20" in line
    lockstep = status.timing_summary(report(), "lockstep")
    assert status.timing_line(lockstep).startswith("timing: lockstep, 501 steps")


# --- readiness (quadsil/graph/topology.py) ------------------------------------------------

def test_unmatched_names_the_first_endpoint_short_of_its_peers():
    edges = [Edge(topics.STATE, ("quad_plant",), ("external", "metrics_recorder")),
             Edge(topics.WRENCH_COMMAND, ("external",),
                               ("noise_injector", "metrics_recorder"))]
    reports = {"quad_plant": {"pub /quad/state": "1"},
               "metrics_recorder": {"sub /quad/state": "1", "sub /quad/wrench_command": "1"},
               "noise_injector": {"sub /quad/wrench_command": "1"}}
    counts = {("pub", topics.STATE): 2, ("sub", topics.STATE): 1,
             ("pub", topics.WRENCH_COMMAND): 2, ("sub", topics.WRENCH_COMMAND): 1}

    def peers(kind, topic):
        return counts[(kind, topic)]

    assert unmatched(edges, reports, peers) == (
        "quad_plant's pub /quad/state (matched 1/2 subscribers)")
    reports["quad_plant"]["pub /quad/state"] = "2"
    assert unmatched(edges, reports, peers) == ""
    counts[("pub", topics.STATE)] = 3                  # a third reader joined: it must match too
    assert "matched 2/3" in unmatched(edges, reports, peers)
    del reports["noise_injector"]                     # no heartbeat yet: nothing is matched
    counts[("pub", topics.STATE)] = 2
    assert unmatched(edges, reports, peers).startswith("noise_injector's sub")


def test_the_recorder_window_holds_the_plant_within_its_steps_and_names_a_stall():
    window = RecorderWindow(steps=3, period_ns=P, timeout=2.0)
    assert [window.allows(k, 0.0) for k in range(5)] == [True] * 3 + [False, False]
    assert window.blocked_since == 0.0
    assert window.stalled(1.9) == ""
    assert window.stalled(2.1).startswith("failed: metrics_recorder has recorded nothing")
    window.record(1 * P)                       # the bag holds steps 0 and 1
    assert window.allows(4, 2.2) and window.blocked_since is None
    assert not window.allows(5, 2.3)
    window.record(0)                           # an older report never moves it back
    assert window.recorded_k == 1
    assert window.stalled(4.2) == "" and window.stalled(4.4) != ""


def test_source_check_names_a_foreign_publisher_a_second_writer_and_a_surplus():
    check = status.SourceCheck({topics.STATE: topics.PLANT_NODE, topics.WRENCH_COMMAND: ""})
    check.saw_publishers(topics.STATE, [("aa", topics.PLANT_NODE)])
    check.saw_publishers(topics.WRENCH_COMMAND, [("bb", "")])
    check.saw_publishers(topics.WRENCH_COMMAND, [("bb", "my_controller")])  # named later
    for seq in (1, 2, 3):
        check.saw_sample(topics.STATE, seq)
    counts = {topics.STATE: 3, topics.WRENCH_COMMAND: 3}
    assert check.reasons(counts, {topics.STATE: 3}) == []           # a clean run
    check.saw_publishers(topics.STATE, [("aa", topics.PLANT_NODE), ("cc", "intruder")])
    check.saw_publishers(topics.WRENCH_COMMAND, [("dd", "my_controller")])  # started twice
    check.saw_sample(topics.STATE, 1)                               # the intruder's first
    assert check.reasons({**counts, topics.STATE: 4}, {topics.STATE: 3}) == [
        "/quad/state had a publisher from outside the run: intruder",
        "/quad/wrench_command had 2 publishers: my_controller, my_controller",
        "/quad/state had samples of a second writer (1 out of sequence)",
        "/quad/state had 1 samples more than the 3 steps"]


def test_a_contaminated_run_is_never_finished():
    end = status.EndReport.from_values(True, topics.STATUS_FINISHED, {"steps": "3"})
    assert status.run_status(end, True, []) == topics.STATUS_FINISHED
    assert status.run_status(end, True, ["/quad/state had ..."]) == topics.STATUS_CONTAMINATED
    expected = {topics.STATE: 3, topics.REFERENCE: 3, topics.WRENCH_COMMAND: 2}
    assert status.exact_counts(expected, "stepped", end) == {topics.STATE: 3, topics.REFERENCE: 3}
    assert status.exact_counts(expected, "lockstep", end) == expected
    failed = status.EndReport.from_values(False, "failed: no command", {"steps": "3"})
    assert status.exact_counts(expected, "lockstep", failed)[topics.REFERENCE] == 4


def test_the_recorders_report_follows_what_it_holds_so_a_late_clock_cannot_deadlock_the_plant():
    window = RecorderWindow(steps=200, period_ns=P, timeout=10.0)
    every = 50 * P
    reported = -1
    # /clock stalls at step 100 (a sample repaired late) while states arrive up to 300,
    # where the window stops the plant; then /clock catches up, and no state comes.
    for k in range(301):
        t = recorder_report(min(k, 100) * P, k * P, reported, every)
        if t is not None:
            reported = t
            window.record(t)
    assert window.recorded_k == 100 and not window.allows(301, 0.0)
    t = recorder_report(300 * P, 300 * P, reported, every)   # the clock caught up
    assert t == 300 * P
    window.record(t)
    assert window.allows(301, 0.1)


def test_an_exit_seen_before_the_end_report_waits_for_it_a_while():
    """A controller that left after its last command failed the run on a loaded machine:
    its exit was seen before the plant's end report was taken (issue 27's suite run)."""
    from quad_contract.status import AFTER_END, EXIT_GRACE_S, FAILED, WAIT, early_exit

    assert early_exit(0.0, None) == WAIT
    assert early_exit(EXIT_GRACE_S - 0.01, None) == WAIT
    assert early_exit(EXIT_GRACE_S + 0.01, None) == FAILED   # no report: the exit ended it
    assert early_exit(0.5, True) == AFTER_END                # a normal end came after it
    assert early_exit(0.5, False) == FAILED                  # a failed end: the exit's doing
