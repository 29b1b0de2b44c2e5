"""Build PX4's px4_msgs (v1.16.0, the messages the PX4 adapter speaks) into this Python.

    python -m quadsil install-px4-msgs

rosidl's own CMake generators, from the pip-installed wheels (the ``px4`` extra), build
quad_contract/interfaces/px4_msgs into sys.prefix: ``px4_msgs.msg`` in site-packages, its
typesupport libraries in sys.prefix/lib, where the ROS wheels' start-up hook puts
LD_LIBRARY_PATH. No colcon, no system ROS, nothing to source. About 2 minutes.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from quad_contract.px4_types import (PACKAGE, PX4_RELEASE, PX4_TYPE_HASHES, installed_hashes,
                                     source_dir)

BUILD_TOOLS = ("cmake", "make", "gcc")
def definition_hash(msg_path: Path) -> str:
    """A .msg file's RIHS01 hash (under msg/ of a px4_msgs folder), computed by rosidl's
    own generator code without a build; PX4_TYPE_HASHES came from PX4's files this way."""
    from rosidl_adapter.msg import convert_msg_to_idl
    from rosidl_generator_type_description import (calculate_type_hash,
                                                   serialize_individual_type_description)
    from rosidl_parser.definition import IdlLocator, Message
    from rosidl_parser.parser import parse_idl_file

    package_dir = msg_path.parent.parent
    with tempfile.TemporaryDirectory() as out:
        idl = convert_msg_to_idl(package_dir, PACKAGE, msg_path.relative_to(package_dir),
                                 Path(out))
        parsed = parse_idl_file(IdlLocator(Path(out), idl.relative_to(out)))
    (message,) = [e for e in parsed.content.elements if isinstance(e, Message)]
    description = serialize_individual_type_description(message.structure.namespaced_type,
                                                        message.structure.members)
    return calculate_type_hash({"type_description": description,
                                "referenced_type_descriptions": []})


def missing_tools() -> list[str]:
    missing = [tool for tool in BUILD_TOOLS if shutil.which(tool) is None]
    for module in ("rosidl_generator_type_description", "catkin_pkg", "ament_package"):
        try:
            __import__(module)
        except ImportError:
            missing.append(module)
    return missing


def unwritable_prefix(prefix: Path = Path(sys.prefix)) -> str:
    """The first folder of prefix that make install writes into and may not ('' none)."""
    import sysconfig

    for folder in (prefix / "lib", prefix / "share", Path(sysconfig.get_paths()["purelib"])):
        probe = folder if folder.exists() else prefix
        try:   # a file made, not access(): root passes access() on a read-only mount
            with tempfile.TemporaryFile(dir=probe):
                pass
        except OSError:
            return str(probe)
    return ""


def cmake_commands(source: Path, build: Path, prefix: Path, python: str) -> list[list[str]]:
    """Configure, build and install: the commands, in order."""
    return [["cmake", str(source), f"-DCMAKE_PREFIX_PATH={prefix}",
             f"-DCMAKE_INSTALL_PREFIX={prefix}", f"-DPython3_EXECUTABLE={python}",
             "-DBUILD_TESTING=OFF", "-DCMAKE_BUILD_TYPE=Release"],
            ["make", "-j2"], ["make", "install"]]


def build(prefix: Path = Path(sys.prefix), log=sys.stderr) -> None:
    """Build and install px4_msgs under prefix; raises CalledProcessError on a failed step."""
    with tempfile.TemporaryDirectory(prefix="px4_msgs_build_") as tmp:
        for command in cmake_commands(source_dir(), Path(tmp), prefix, sys.executable):
            done = subprocess.run(command, cwd=tmp, capture_output=True, text=True)
            if done.returncode != 0:
                log.write(done.stdout[-4000:] + done.stderr[-4000:])
                raise subprocess.CalledProcessError(done.returncode, command)


USAGE = ("usage: python -m quadsil install-px4-msgs\n\n"
         f"Build PX4's message types ({PX4_RELEASE}) with rosidl's generators and install "
         "them into this Python (no options; the px4 extra, cmake, make and gcc).")


def main(argv: list[str]) -> int:
    if argv in (["-h"], ["--help"]):
        print(USAGE)
        return 0
    if argv:
        print(f"install-px4-msgs: unexpected argument {argv[0]!r}; it takes none", file=sys.stderr)
        return 2
    missing = missing_tools()
    if missing:
        print(f"install-px4-msgs: missing {', '.join(missing)}; install them with "
              f"python -m pip install -e '.[px4]' (cmake, make and gcc from the system)",
              file=sys.stderr)
        return 2
    unwritable = unwritable_prefix()
    if unwritable:   # it built for 47 s, then printed CMake's install error
        print(f"install-px4-msgs: cannot install into {unwritable}: not writable (use a "
              f"virtual environment of your own, or the right to write there)", file=sys.stderr)
        return 2
    print(f"building px4_msgs ({PX4_RELEASE}, {len(PX4_TYPE_HASHES)} messages) into "
          f"{sys.prefix} ...", flush=True)
    try:
        build()
    except KeyboardInterrupt:   # a traceback of 24 lines before
        print("install-px4-msgs: interrupted; px4_msgs may be partly installed: run it again",
              file=sys.stderr)
        return 130
    except subprocess.CalledProcessError as error:
        print(f"install-px4-msgs: {' '.join(error.cmd[:1])} failed (exit {error.returncode}); "
              f"its output is above", file=sys.stderr)
        return 1
    hashes = installed_hashes()
    wrong = sorted(n for n, h in PX4_TYPE_HASHES.items() if hashes.get(n) != h)
    if wrong:
        print(f"install-px4-msgs: built, but these types' hashes are not PX4 {PX4_RELEASE}'s: "
              f"{', '.join(wrong)}", file=sys.stderr)
        return 1
    print(f"px4_msgs installed: {len(hashes)} types, RIHS01 hashes equal to PX4 {PX4_RELEASE}'s")
    return 0
