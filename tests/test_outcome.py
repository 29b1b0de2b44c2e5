"""quadsil.graph.outcome: how what the orchestrator learnt settles into the manifest (core)."""

from quadsil.graph.outcome import (EXITED_AFTER_END, INTERRUPTED_TEXT, RECORDER_STOPPED,
                                   STRAYS_KILLED, UNREADABLE, Outcome, ending_error, settled)

FINISHED = {"status": "finished", "bag": "bag", "noise": "brown", "controller": "pid",
            "seed": 0}


def test_a_clean_run_s_manifest_is_the_recorder_s_unchanged():
    assert settled(FINISHED, Outcome(), "pid") == FINISHED
    assert ending_error(FINISHED, Outcome()) is None


def test_a_recorder_that_never_wrote_its_manifest_fails_the_run_with_its_last_word():
    early = {**FINISHED, "status": "running"}
    said = Outcome(recorder_said="error: no space left on device: bag/bag.mcap",
                   recorder_exit="metrics_recorder exited with code 1")
    assert ending_error(early, said) == "no space left on device: bag/bag.mcap"
    quiet = Outcome(recorder_said="closing", recorder_exit="metrics_recorder exited with code -9")
    manifest = settled(early, quiet, "pid")
    assert manifest["status"] == "failed"
    assert manifest["failure"] == "metrics_recorder exited with code -9 before it wrote the manifest"


def test_a_recorder_stopped_itself_fails_the_run_though_nothing_raised():
    manifest = settled({**FINISHED, "status": "interrupted"}, Outcome(), "pid")
    assert manifest["status"] == "failed" and manifest["failure"] == RECORDER_STOPPED


def test_nodes_gone_after_the_end_are_noted_only_when_the_run_ended_well():
    seen = Outcome(exited_after_end=["controller exited with code 0"])
    assert settled(FINISHED, seen, "pid")[EXITED_AFTER_END] == ["controller exited with code 0"]
    failed = Outcome(error="quad_plant exited with code 1", exited_after_end=["x"])
    assert EXITED_AFTER_END not in settled(FINISHED, failed, "pid")


def test_strays_are_named_whatever_the_end():
    for seen in (Outcome(strays_killed=["123: python law"]),
                 Outcome(error="boom", strays_killed=["123: python law"])):
        assert settled(FINISHED, seen, "pid")[STRAYS_KILLED] == ["123: python law"]


def test_an_error_or_an_interrupt_overrides_a_finished_status():
    failed = settled(FINISHED, Outcome(error="controller exited with code 1"), "pid")
    assert failed["status"] == "failed" and failed["failure"] == "controller exited with code 1"
    stopped = settled(FINISHED, Outcome(error="", interrupted=True), "pid")
    assert stopped["status"] == "interrupted" and stopped["failure"] == INTERRUPTED_TEXT


def test_a_px4_run_is_named_after_its_node_and_keeps_the_bridge_s_report():
    report = {"offboard_node": "offboard_control", "commands": []}
    manifest = settled(FINISHED, Outcome(flight_stack=report), "px4")
    assert manifest["flight_stack"] == report and manifest["controller"] == "px4:offboard_control"


def test_labels_the_nodes_did_not_load_fail_a_finished_run():
    manifest = settled(FINISHED, Outcome(labels_loaded={"seed": 3}), "pid")
    assert manifest["status"] == "failed" and "seed" in manifest["failure"]
    assert settled(FINISHED, Outcome(labels_loaded={"seed": 0}), "pid") == FINISHED


def test_an_unreadable_manifest_is_a_failed_run_that_says_so():
    manifest = settled(None, Outcome(), "pid")
    assert manifest == {"status": "failed", "bag": None, "failure": UNREADABLE}


def test_settling_leaves_the_read_back_manifest_as_it_was():
    read_back = dict(FINISHED)
    settled(read_back, Outcome(error="x", strays_killed=["1: y"]), "pid")
    assert read_back == FINISHED
