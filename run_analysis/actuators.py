"""What the actuators did: the wrench the rotors delivered and how often each limit held
(pure, no rclpy).

The plant limits each torque U2..U4 to ±max_torque, mixes (Eq. 13) and clips each
rotor speed to [0, max_rotor_speed]; what the clipped rotors produce (Eq. 12) is what
drove the vehicle. The bag holds the applied wrench (command + noise, before the limits)
and the rotor speeds (after them), so both ends can be compared.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from quad_contract import topics
from quad_contract.vehicle import VEHICLE_PARAMS, QuadParams, quad_params, wrench_from_rotor_speeds


def vehicle_of(run_dir: Path) -> QuadParams:
    """The plant's vehicle in a run folder.

    Parameters
    ----------
    run_dir : path
        The run folder; its params.yaml's quad_plant section is read (a value it does not
        set is Table 1's).

    Returns
    -------
    QuadParams
        Mass (kg), inertias (kg m^2), max_torque (N m), max_rotor_speed (rad/s), ...
    """
    params = yaml.safe_load((Path(run_dir) / "params.yaml").read_text()) or {}
    section = (params.get(topics.PLANT_NODE) or {}).get("ros__parameters") or {}
    return quad_params({p.name: section.get(p.name, p.default) for p in VEHICLE_PARAMS})


def delivered_wrench(rotor_speeds: np.ndarray, vehicle: QuadParams) -> np.ndarray:
    """The wrench that rotor speeds produce (Eq. 12): what drove the vehicle.

    Parameters
    ----------
    rotor_speeds : (K, 4) array
        Rotor speeds, rad/s, as the plant used them (after its clip).
    vehicle : QuadParams
        Thrust and drag coefficients, arm length.

    Returns
    -------
    (K, 4) ndarray
        U1 (N), U2..U4 (N m), one row per step.
    """
    return np.array([wrench_from_rotor_speeds(w, vehicle) for w in np.asarray(rotor_speeds)]
                    ).reshape(-1, 4)


def saturation_fractions(applied: np.ndarray, rotor_speeds: np.ndarray,
                         vehicle: QuadParams) -> dict[str, float]:
    """The fraction of control steps (0..1) each limit held.

    Parameters
    ----------
    applied : (K, 4) array
        The wrench that reached the plant, before its limits: U1 (N), U2..U4 (N m).
    rotor_speeds : (K, 4) array
        The rotor speeds the plant used, rad/s (after its clip).
    vehicle : QuadParams
        Its limits: max_torque (N m), max_rotor_speed (rad/s).

    Returns
    -------
    dict
        ``rotor_1`` .. ``rotor_4``: at 0 or at max_rotor_speed; ``u2`` .. ``u4``: beyond
        ±max_torque. Steps with a NaN (none recorded) are left out; NaN when none is left.
    """
    applied, rotor_speeds = np.asarray(applied, float), np.asarray(rotor_speeds, float)
    out = {}
    w_max = vehicle.max_rotor_speed
    for i in range(4):
        w = rotor_speeds[:, i][np.isfinite(rotor_speeds[:, i])]
        out[f"rotor_{i + 1}"] = _fraction((w <= 0.0) | (w >= w_max))
    for i in range(1, 4):
        u = applied[:, i][np.isfinite(applied[:, i])]
        out[f"u{i + 1}"] = _fraction(np.abs(u) > vehicle.max_torque)
    return out


def _fraction(held: np.ndarray) -> float:
    return float(np.mean(held)) if held.size else float("nan")
