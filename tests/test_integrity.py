"""Bags that detect their own damage (quad_contract/integrity.py), without ROS."""

import zlib

import pytest

from metrics_recorder import recover
from quad_contract import integrity
from metrics_recorder.bag import BagRecorder
from quad_contract.runfolder import BAG_DIGEST, BAG_DIR, write_manifest
from run_analysis.cli import main as analysis_main
from run_analysis.reader import raw_messages
from quad_contract import cdr, topics

STEPS = 3000  # a few 1 MiB chunks


def recording(run_dir, steps=400):
    """A recorder mid-run: /clock and /quad/state written for steps."""
    bag = BagRecorder(run_dir / BAG_DIR, {topics.CLOCK: topics.TYPES[topics.CLOCK],
                                          topics.STATE: topics.TYPES[topics.STATE]})
    for k in range(steps):
        sec, nanosec = divmod(k * 10_000_000, 1_000_000_000)
        bag.write(topics.CLOCK, k * 10_000_000, cdr.encode_clock(sec, nanosec))
        bag.write(topics.STATE, k * 10_000_000, cdr.encode_odometry(
            sec, nanosec, b"world", b"base_link", (0.0, 0.0, k * 1e-3), (0.0, 0.0, 0.0, 1.0),
            (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    return bag


def write_bag(run_dir, steps=STEPS, bound=False):
    """A closed bag of /clock and /quad/state, as the recorder writes it (bound: with its
    digest in the manifest, as the recorder keeps it)."""
    recording(run_dir, steps).close()
    mcap_file = next((run_dir / BAG_DIR).glob("*.mcap"))
    write_manifest(run_dir, {"status": "finished", "seed": 4, **(
        {BAG_DIGEST: integrity.digest(mcap_file.read_bytes())} if bound else {})})
    return mcap_file


def test_a_closed_bag_carries_every_crc_and_the_mcap_library_agrees(tmp_path):
    mcap_file = write_bag(tmp_path)
    where = integrity.layout(mcap_file.read_bytes(), "bag")
    assert len(where.chunks) >= 2
    data = mcap_file.read_bytes()
    for offset, records in where.chunks:
        stored = int.from_bytes(data[offset + 33: offset + 37], "little")
        assert stored == zlib.crc32(records) != 0
    from mcap.stream_reader import StreamReader
    with open(mcap_file, "rb") as f:  # an independent reader that checks every CRC
        assert sum(1 for _ in StreamReader(f, validate_crcs=True).records) > 2 * STEPS
    integrity.verify(mcap_file)


def overwrite(path, at, data):
    """dd of=PATH bs=1 seek=AT conv=notrunc: bytes changed in place, the size kept."""
    with open(path, "r+b") as f:
        f.seek(at)
        f.write(data)


def test_a_whole_bag_reads_back_as_it_was_written(tmp_path):
    bag = recording(tmp_path)
    bag.close()
    assert integrity.read_back_problem(bag.mcap_path, bag.written()) == ""
    found = integrity.read_back(bag.mcap_path)
    assert found.counts == {topics.CLOCK: 400, topics.STATE: 400}
    assert found.schemas[topics.CLOCK].startswith(b"builtin_interfaces/Time clock")


@pytest.mark.parametrize("at, says", [
    (200, "message definitions are not the ones written for /clock"),   # issue 42's dd
    ("a message", "messages are not the bytes that were written on /quad/state"),
])
def test_bytes_changed_in_place_during_the_run_fail_the_read_back(tmp_path, at, says):
    """The bag's CRCs are filled in as it closes, so they matched the damaged bytes, and
    the run ended finished (issue 42: dd ... seek=200 count=64 conv=notrunc)."""
    bag = recording(tmp_path)
    bag.cut_chunk()   # on disk, as a second of the run is
    data = bag.mcap_path.read_bytes()
    if at == "a message":   # the z of a state, bytes of a float64 that stays a float64
        at = data.index(cdr.encode_odometry(1, 0, b"world", b"base_link", (0.0, 0.0, 0.1),
                                            (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0),
                                            (0.0, 0.0, 0.0))) + 60
        overwrite(bag.mcap_path, at, b"\x00\x00\x00\x00\x00\x00\xf0\x3f")
    else:
        overwrite(bag.mcap_path, at, b"\x00" * 64)
    bag.close()
    integrity.verify(bag.mcap_path)   # the CRCs were sealed over the damage
    assert says in integrity.read_back_problem(bag.mcap_path, bag.written())


@pytest.mark.parametrize("where", [0.3, 0.6, 0.97])
def test_a_flipped_byte_anywhere_is_named(tmp_path, where):
    mcap_file = write_bag(tmp_path)
    data = bytearray(mcap_file.read_bytes())
    data[int(len(data) * where)] ^= 0x01
    mcap_file.write_bytes(bytes(data))
    with pytest.raises(integrity.BagDamaged, match="fails its CRC|truncated|declares"):
        integrity.verify(mcap_file)
    with pytest.raises(ValueError):
        raw_messages(tmp_path / BAG_DIR)


@pytest.mark.parametrize("keep", [0, 5000, 0.5])
def test_a_truncated_or_empty_bag_is_one_line_exit_2_and_recoverable(tmp_path, keep, capsys):
    mcap_file = write_bag(tmp_path)
    data = mcap_file.read_bytes()
    mcap_file.write_bytes(data[: int(len(data) * keep) if isinstance(keep, float) else keep])
    for command in ("info", "metrics"):
        # In this process: python -m run_analysis is this main (a process of it took 1 s
        # to start), and test_tools.py checks its one-line exits as a process.
        assert analysis_main([command, str(tmp_path)]) == 2
        [line] = capsys.readouterr().err.strip().splitlines()
        assert line.startswith("error: ") and ("truncated" in line or "empty" in line)
    if isinstance(keep, float):  # metadata.yaml is there, but the file is not whole
        counts = recover.recover(tmp_path)
        assert 0 < counts[topics.STATE] < STEPS
        states = [t for t, _ in raw_messages(tmp_path / BAG_DIR)[topics.STATE]]
        assert states == [k * 10_000_000 for k in range(len(states))]


def test_recover_twice_neither_nests_nor_loses_the_first_result(tmp_path):
    mcap_file = write_bag(tmp_path)
    data = mcap_file.read_bytes()
    mcap_file.write_bytes(data[: len(data) // 2])
    (tmp_path / BAG_DIR / "metadata.yaml").unlink()     # as a killed recorder leaves it
    first = recover.recover(tmp_path)
    with pytest.raises(ValueError, match="nothing to recover"):
        recover.recover(tmp_path)
    assert not (tmp_path / recover.PARTIAL_DIR / BAG_DIR).exists()
    assert {t: len(v) for t, v in raw_messages(tmp_path / BAG_DIR).items()} == first
    manifest = (tmp_path / "manifest.json").read_text()
    assert '"seed": 4' in manifest and '"recovered"' in manifest


def test_metadata_names_the_distribution_and_each_topics_offered_qos(tmp_path):
    import yaml
    from metrics_recorder.node import OFFERED_QOS
    bag = BagRecorder(tmp_path / BAG_DIR, {topics.CLOCK: topics.TYPES[topics.CLOCK],
                                           topics.WRENCH_COMMAND: topics.TYPES[topics.WRENCH_COMMAND]},
                      {topics.CLOCK: OFFERED_QOS})
    bag.write(topics.CLOCK, 0, cdr.encode_clock(0, 0))
    bag.close()
    info = yaml.safe_load((tmp_path / BAG_DIR / "metadata.yaml").read_text())
    info = info["rosbag2_bagfile_information"]
    assert info["ros_distro"] == "jazzy"  # rosbags wrote its own name
    offered = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
               for t in info["topics_with_message_count"]}
    [clock] = offered[topics.CLOCK]
    assert (clock["reliability"], clock["durability"], clock["history"], clock["depth"]) == (
        "reliable", "transient_local", "keep_last", 1000)
    assert offered[topics.WRENCH_COMMAND] == []  # e.g. an external controller's: unknown
    integrity.verify(next((tmp_path / BAG_DIR).glob("*.mcap")))


def test_metadata_is_written_with_libyaml_and_reads_the_same_in_pure_python(tmp_path):
    """rosbags' YAML (ruamel.yaml) uses libyaml where ruamel.yaml.clib is installed, a
    dependency of ours for its speed; the pure-Python parser, its plain twin, agrees."""
    from ruamel.yaml import YAML, main
    assert main.CEmitter is not None, "ruamel.yaml.clib is missing: pip install -e ."
    mcap_file = write_bag(tmp_path, steps=3)
    text = (mcap_file.parent / "metadata.yaml").read_text()
    assert YAML(typ="safe", pure=True).load(text) == YAML(typ="safe").load(text)


@pytest.mark.parametrize("into_index", [1, 9, 30])
def test_a_bag_cut_inside_a_chunk_s_message_index_is_salvaged_whole(tmp_path, into_index):
    """A cut a few bytes into the message-index records after a chunk (a full disk, 1680
    and 1700 KiB in issue 25) raised struct.error; the chunk before it is complete."""
    import struct

    mcap_file = write_bag(tmp_path)
    data = mcap_file.read_bytes()
    offset, records = integrity.layout(data, "bag").chunks[0]
    (length,) = struct.unpack_from("<Q", data, offset + 1)
    end = offset + integrity.RECORD_HEAD + length
    assert data[end] == 0x07   # a MessageIndex record follows the chunk
    mcap_file.write_bytes(data[: end + into_index])
    _, found = recover.salvage(mcap_file)
    first_chunk = integrity.Layout([(offset, records)], 0, 0, 0, {})
    in_chunk = len(list(integrity.scan_messages(data, first_chunk, None)))
    assert len(found) == in_chunk > 0


def test_a_recorder_that_dies_loses_at_most_one_second_of_simulated_time(tmp_path):
    """The bag as a SIGKILLed recorder leaves it (never closed): every whole second before
    the newest /clock is in complete chunks on disk. 1 MiB chunks lost up to 8.5 s."""
    bag = BagRecorder(tmp_path / BAG_DIR, {topics.CLOCK: topics.TYPES[topics.CLOCK],
                                           topics.STATE: topics.TYPES[topics.STATE]})
    steps = 3000   # 30 s at 100 Hz
    for k in range(steps):
        sec, nanosec = divmod(k * 10_000_000, 1_000_000_000)
        bag.write(topics.CLOCK, k * 10_000_000, cdr.encode_clock(sec, nanosec))
        bag.write(topics.STATE, k * 10_000_000, cdr.encode_odometry(
            sec, nanosec, b"world", b"base_link", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0),
            (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    left = tmp_path / "left.mcap"
    left.write_bytes(bag.mcap_path.read_bytes())   # what is on disk now
    bag.close()
    _, found = recover.salvage(left)
    states = [t for topic, t, _ in found if topic == topics.STATE]
    assert states == [k * 10_000_000 for k in range(len(states))]
    assert len(states) >= steps - 100, len(states)


def hostile_run(tmp_path, kind):
    import os

    run = tmp_path / kind
    write_bag(run, steps=50)
    bag, manifest_file = next((run / BAG_DIR).glob("*.mcap")), run / "manifest.json"
    if kind == "bag_folder":
        bag.unlink()
        bag.mkdir()
    elif kind == "bag_fifo":
        bag.unlink()
        os.mkfifo(bag)
    elif kind == "bag_dev_zero":
        bag.unlink()
        bag.symlink_to("/dev/zero")
    elif kind == "manifest_folder":
        manifest_file.unlink()
        manifest_file.mkdir()
    elif kind == "manifest_list":
        manifest_file.write_text("[1, 2, 3]")
    elif kind == "manifest_status_7":   # "note: run 7 (finished)" before (issue 42)
        manifest_file.write_text('{"status": 7}')
    return run


@pytest.mark.parametrize("kind, says", [
    ("bag_folder", "not a regular file"), ("bag_fifo", "not a regular file"),
    ("bag_dev_zero", "not a regular file"), ("manifest_folder", "not a regular file"),
    ("manifest_list", "a JSON object expected, got list"),
    ("manifest_status_7", "its status 7 is not a word")])
@pytest.mark.parametrize("command", ["info", "metrics", "recover"])
def test_a_hostile_run_folder_is_one_line_exit_2_and_never_hangs(tmp_path, capsys, kind, says,
                                                                  command):
    """Each gave IsADirectoryError or a TypeError, or blocked on the FIFO (issue 25)."""
    from metrics_recorder.cli import main as recorder_main
    from run_analysis.cli import main as analysis_main

    main = recorder_main if command == "recover" else analysis_main
    run = hostile_run(tmp_path, kind)
    assert main([command, str(run)]) == 2
    [line] = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("error: ")
    if command != "recover" or kind.startswith("bag"):   # recover reads no manifest
        assert says in line, line


@pytest.mark.parametrize("command", ["info", "metrics"])
def test_a_bag_swapped_for_another_runs_is_refused(tmp_path, capsys, command):
    """info reported the metadata's counts while metrics silently used the other bag (issue 25)."""
    from run_analysis.cli import main

    mine, other = write_bag(tmp_path / "mine", 50, bound=True), write_bag(tmp_path / "other", 20)
    assert main([command, str(tmp_path / "mine")]) == 0
    capsys.readouterr()
    mine.write_bytes(other.read_bytes())
    assert main([command, str(tmp_path / "mine")]) == 2
    [line] = capsys.readouterr().err.strip().splitlines()
    assert line.startswith(f"error: {mine}: not this run's bag: its SHA-256"), line


def test_statistics_of_a_folder_no_campaign_made_is_one_line_and_writes_nothing(tmp_path, capsys):
    """An IndexError traceback, after its report folder was made (issue 25)."""
    from run_analysis.cli import main

    write_bag(tmp_path / "runs" / "white_pid", 20, bound=True)  # no scale, no injection
    assert main(["statistics", str(tmp_path)]) == 2
    [line] = capsys.readouterr().err.strip().splitlines()
    assert line == (f"error: {tmp_path}/runs/white_pid: not a campaign's run (no scale and "
                    f"injection in its tags or its name); statistics reads a folder that "
                    f"run_campaign.py made")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs"]


@pytest.mark.graph  # a fresh interpreter under a memory limit
def test_info_on_a_bag_larger_than_memory_is_one_line_naming_its_size(tmp_path):
    # An 8 GiB sparse bag.mcap under ulimit -v raised MemoryError: info reads the file whole.
    import resource
    import subprocess
    import sys
    (tmp_path / BAG_DIR).mkdir()
    with open(tmp_path / BAG_DIR / "bag.mcap", "wb") as f:
        f.truncate(8 << 30)

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))
    result = subprocess.run([sys.executable, "-m", "run_analysis", "info", str(tmp_path)],
                            capture_output=True, text=True, preexec_fn=limit, timeout=120)
    assert result.returncode == 2 and result.stderr.count("\n") == 1, result.stderr
    assert result.stderr == (f"error: {tmp_path}/bag/bag.mcap: 8.0 GiB, more than this process "
                             f"can hold to check it (a bag of quadsil's is about 3.4 MB for 20 "
                             f"s at 100 Hz); a foreign or sparse file?\n")
