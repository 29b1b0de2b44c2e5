"""Build PX4's px4_msgs (v1.16.0, the messages the PX4 adapter speaks) into this Python.

    python -m quadsil install-px4-msgs

rosidl's own CMake generators, from the pip-installed wheels (the ``px4`` extra), build
quadsil/interfaces/px4_msgs into sys.prefix: ``px4_msgs.msg`` in site-packages, its
typesupport libraries in sys.prefix/lib, where the ROS wheels' start-up hook puts
LD_LIBRARY_PATH. No colcon, no system ROS, nothing to source. About 2 minutes.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
from importlib import resources
from pathlib import Path

PACKAGE = "px4_msgs"
PX4_RELEASE = "v1.16.0"
BUILD_TOOLS = ("cmake", "make", "gcc")
INSTALL_HINT = "python -m pip install -e '.[px4]' && python -m quadsil install-px4-msgs"

# RIHS01 type hashes of PX4's own px4_msgs at v1.16.0 (PX4/px4_msgs 392e831), computed by
# rosidl_generator_type_description from PX4's unmodified .msg files; the hash covers
# field names, types and order. docs/flight_stacks.md says how to recompute them.
PX4_TYPE_HASHES = {
    "ActuatorMotors": "RIHS01_78573ab1d26b08f3f494a16476cc896af5f8dceb64f6f723b4a2533ff2fbd321",
    "OffboardControlMode":
        "RIHS01_e87463f252f320d2f197d1feadd643b8645e5ef53a2b158dccfdf11372e00f9f",
    "TimesyncStatus": "RIHS01_e41cb05a033818ad8025bcc7b2a06ab536cb2f93f9d1f31362c2f9bcc641f161",
    "TrajectorySetpoint":
        "RIHS01_9a7deb0cb7db5e52b441169a284b90188c4efdf06b302d55cb1db33ca0358c1a",
    "VehicleAttitudeSetpoint":
        "RIHS01_b32689c55cd7dfeb33cb06faeef7c4a7cebc1d4a58acedcc73ec16951304662b",
    "VehicleCommand": "RIHS01_1f0ab537807e2e20e04826633ea2c52e5431bea8eb0187152ff23bd07f1dd30b",
    "VehicleCommandAck":
        "RIHS01_36038d69f9db90980fb8fe154f27f22dffed0c35e530b32413cf0456aa8a29e2",
    "VehicleOdometry": "RIHS01_4295b96ad312084aa35c84bdcec65ba2f57eb4f6a293d57d52d95acbe99ff817",
    "VehicleRatesSetpoint":
        "RIHS01_dd5600094f522966ef850e22847b52fa6addb66795b4631c69a2ce0a8efe4063",
    "VehicleStatus": "RIHS01_828bddbb7d4c2aa6ad93757955f6893be1ec5d8f11885ec7715bcdd76b5226c9",
    "VehicleThrustSetpoint":
        "RIHS01_5b8b4a61e95ed82423c5fc0f84ecf29f9826a133865b9ffffa1be73977bff738",
    "VehicleTorqueSetpoint":
        "RIHS01_d7b656099f58e33581992e4935818baf4ae9d7b0b2d28e03e9a67a21c8e1cb0e",
}


def source_dir() -> Path:
    """The ament package's source (package data, so a non-editable install has it)."""
    return Path(str(resources.files("quadsil") / "interfaces" / PACKAGE))


def message_definitions() -> dict[str, str]:
    """Type name -> the .msg text, as the bag's type registration needs it."""
    return {p.stem: p.read_text() for p in sorted((source_dir() / "msg").glob("*.msg"))}


def installed_hashes(prefix: Path = Path(sys.prefix)) -> dict[str, str]:
    """Type name -> RIHS01 hash of the px4_msgs installed under prefix ({} if none)."""
    out = {}
    for path in sorted((prefix / "share" / PACKAGE / "msg").glob("*.json")):
        hashes = json.loads(path.read_text())["type_hashes"]
        out[path.stem] = next(h["hash_string"] for h in hashes
                              if h["type_name"] == f"{PACKAGE}/msg/{path.stem}")
    return out


def installed() -> bool:
    """Whether px4_msgs of this release is importable here."""
    try:
        import px4_msgs.msg  # noqa: F401
    except ImportError:
        return False
    return installed_hashes() == PX4_TYPE_HASHES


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


def main(argv: list[str]) -> int:
    if argv:
        print(f"install-px4-msgs: unexpected argument {argv[0]!r}; it takes none", file=sys.stderr)
        return 2
    missing = missing_tools()
    if missing:
        print(f"install-px4-msgs: missing {', '.join(missing)}; install them with "
              f"python -m pip install -e '.[px4]' (cmake, make and gcc from the system)",
              file=sys.stderr)
        return 2
    print(f"building px4_msgs ({PX4_RELEASE}, {len(PX4_TYPE_HASHES)} messages) into "
          f"{sys.prefix} ...", flush=True)
    try:
        build()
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
