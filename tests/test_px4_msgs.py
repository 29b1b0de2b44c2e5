"""px4_msgs from pip-installed rosidl: PX4 v1.16.0's wire contract, hash for hash (core)."""

import functools
import importlib.util
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

from helpers.cache import kept
from quad_contract import px4_types
from quadsil import px4_msgs_build as build

ROSIDL = ("rosidl_adapter", "rosidl_parser", "rosidl_generator_type_description")
HAS_ROSIDL = all(importlib.util.find_spec(m) for m in ROSIDL)


@functools.cache
def _hashing_code() -> bytes:
    """The code a definition's hash comes from: definition_hash's source, and the files of
    rosidl's packages and of lark (read once per session, not once per message)."""
    parts = [inspect.getsource(build.definition_hash).encode()]
    for package in (*ROSIDL, "lark"):
        folder = Path(importlib.util.find_spec(package).origin).parent
        parts += [str(source.relative_to(folder)).encode() + source.read_bytes()
                  for source in sorted(folder.rglob("*"))
                  if source.is_file() and "__pycache__" not in source.parts]
    return b"\0".join(parts)


def definition_hash(path: Path, cache) -> str:
    """build.definition_hash(path), kept (helpers.cache.kept) under what it is a function of:
    the file's bytes and _hashing_code(). rosidl's Earley parser takes 4 to 7 s for these
    files (2.6 s for VehicleCommand alone)."""
    return kept(cache, f"quadsil/px4_definition_hash/{path.stem}",
                path.read_bytes() + b"\0" + _hashing_code(), lambda: build.definition_hash(path))


@pytest.mark.skipif(not HAS_ROSIDL, reason="rosidl generators not installed (the px4 extra)")
def test_each_message_definition_hashes_to_px4_v1_16_s_own(result_cache):
    msgs = sorted((px4_types.source_dir() / "msg").glob("*.msg"))
    assert [p.stem for p in msgs] == sorted(px4_types.PX4_TYPE_HASHES)
    for path in msgs:
        assert definition_hash(path, result_cache) == px4_types.PX4_TYPE_HASHES[path.stem], path.stem


@pytest.mark.skipif(not HAS_ROSIDL, reason="rosidl generators not installed (the px4 extra)")
def test_a_renamed_field_changes_the_hash(tmp_path):
    """The hash covers field names: the check above can fail."""
    msg = tmp_path / "px4_msgs" / "msg" / "VehicleThrustSetpoint.msg"
    msg.parent.mkdir(parents=True)
    text = (px4_types.source_dir() / "msg" / "VehicleThrustSetpoint.msg").read_text()
    msg.write_text(text.replace("xyz", "xyz_body"))
    assert build.definition_hash(msg) != px4_types.PX4_TYPE_HASHES["VehicleThrustSetpoint"]


class DictCache(dict):
    """pytest's cache, in memory: get(key, default) and set(key, value)."""

    def set(self, key, value):
        self[key] = value


@pytest.mark.skipif(not HAS_ROSIDL, reason="rosidl generators not installed (the px4 extra)")
def test_a_kept_hash_serves_only_the_same_file(tmp_path):
    msg = tmp_path / "px4_msgs" / "msg" / "VehicleThrustSetpoint.msg"
    msg.parent.mkdir(parents=True)
    text = (px4_types.source_dir() / "msg" / "VehicleThrustSetpoint.msg").read_text()
    msg.write_text(text)
    cache = DictCache()
    assert definition_hash(msg, cache) == px4_types.PX4_TYPE_HASHES["VehicleThrustSetpoint"]
    msg.write_text(text.replace("xyz", "xyz_body"))
    assert definition_hash(msg, cache) == build.definition_hash(msg)
    assert definition_hash(msg, cache) != px4_types.PX4_TYPE_HASHES["VehicleThrustSetpoint"]


@pytest.mark.skipif(not px4_types.installed(), reason="px4_msgs not built (install-px4-msgs)")
def test_the_built_types_carry_px4_s_hashes_and_import_from_python():
    assert px4_types.installed_hashes() == px4_types.PX4_TYPE_HASHES
    from px4_msgs.msg import VehicleCommand, VehicleStatus
    assert VehicleCommand.VEHICLE_CMD_DO_SET_MODE == 176
    assert VehicleStatus.NAVIGATION_STATE_OFFBOARD == 14


def test_the_bag_typestore_knows_every_px4_type_from_the_same_text():
    from metrics_recorder.bag import bag_typestore

    store = bag_typestore(["px4_msgs/msg/VehicleOdometry"])
    for name in px4_types.PX4_TYPE_HASHES:
        assert f"px4_msgs/msg/{name}" in store.fielddefs
    fields = [f[0] for f in store.fielddefs["px4_msgs/msg/VehicleOdometry"][1]]
    assert fields[:4] == ["timestamp", "timestamp_sample", "pose_frame", "position"]


def test_install_px4_msgs_takes_no_arguments():
    done = subprocess.run([sys.executable, "-m", "quadsil", "install-px4-msgs", "--prefix=x"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.strip() == ("install-px4-msgs: unexpected argument '--prefix=x'; "
                                   "it takes none")


def test_install_px4_msgs_help_says_what_it_does(capsys):
    """--help was refused as an unexpected argument (exit 2)."""
    assert build.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: python -m quadsil install-px4-msgs\n") and px4_types.PX4_RELEASE in out


def test_a_prefix_it_cannot_write_is_one_line_before_any_build(monkeypatch, tmp_path, capsys):
    """It built for 47 s, then printed 34 lines of CMake and 'make failed' (issue 42)."""
    monkeypatch.setattr(build, "missing_tools", lambda: [])
    monkeypatch.setattr(build, "unwritable_prefix", lambda: str(tmp_path))
    monkeypatch.setattr(build, "build", lambda: pytest.fail("built into an unwritable prefix"))
    assert build.main([]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"cannot install into {tmp_path}: not writable" in err


def test_the_prefix_probe_makes_a_file_where_make_install_writes(tmp_path, monkeypatch):
    import sysconfig

    monkeypatch.setattr(sysconfig, "get_paths", lambda: {"purelib": str(tmp_path / "site")})
    (tmp_path / "lib").mkdir()
    assert build.unwritable_prefix(tmp_path) == ""   # share/ and site/ not made yet: the prefix
    (tmp_path / "lib").rmdir()
    (tmp_path / "lib").write_text("a file where a folder belongs")
    assert build.unwritable_prefix(tmp_path) == str(tmp_path / "lib")


def test_ctrl_c_during_the_build_is_one_line_and_exit_130(monkeypatch, capsys):
    def interrupted():
        raise KeyboardInterrupt

    monkeypatch.setattr(build, "missing_tools", lambda: [])
    monkeypatch.setattr(build, "unwritable_prefix", lambda: "")
    monkeypatch.setattr(build, "build", interrupted)
    assert build.main([]) == 130
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "interrupted" in err
