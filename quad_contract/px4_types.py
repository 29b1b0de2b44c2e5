"""PX4's own message types (px4_msgs of PX4 v1.16.0), as the contract carries them.

The .msg files (``quad_contract/interfaces/px4_msgs``, package data) are PX4's, field for
field; their RIHS01 hashes prove it. ``quadsil.px4_msgs_build`` builds them into a
Python; the bag registers their text, so a reader needs no build (pure, no rclpy).
"""

from __future__ import annotations

import json
import sys
from importlib import resources
from pathlib import Path

PACKAGE = "px4_msgs"
PX4_RELEASE = "v1.16.0"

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


# How to build them into this Python (quadsil.px4_msgs_build), for the one-line refusals.
INSTALL_HINT = "python -m pip install -e '.[px4]' && python -m quadsil install-px4-msgs"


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


def source_dir() -> Path:
    """The ament package's source (package data, so a non-editable install has it)."""
    return Path(str(resources.files("quad_contract") / "interfaces" / PACKAGE))


def message_definitions() -> dict[str, str]:
    """Type name -> the .msg text, as the bag's type registration needs it."""
    return {p.stem: p.read_text() for p in sorted((source_dir() / "msg").glob("*.msg"))}
