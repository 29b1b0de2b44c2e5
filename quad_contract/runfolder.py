"""A run folder, the product's output: its layout, its manifest and its live lock (pure).

RUN/bag/ (rosbag2, MCAP), RUN/manifest.json (what the run was and how it ended, see
docs/interfaces.md), RUN/run.lock (held while the run lives). The orchestrator and the
recorder write them; recover, the analysis and the API read them.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
from pathlib import Path
from typing import Any

from quad_contract import locks

BAG_DIR = "bag"
MANIFEST = "manifest.json"
SIGNALS_FILE = "signals.npz"  # a simulated run's arrays, in place of a bag (engine simulate)

# What made a run: the graph of ROS processes (a bag, the reference), or the same closed
# loop computed in one process (quadsil.simulate: arrays, no ROS).
ENGINE_GRAPH = "graph"
ENGINE_SIMULATE = "simulate"
ENGINE_BATCH = "batch"   # simulate's closed loop, many runs at once as arrays
ENGINES = (ENGINE_GRAPH, ENGINE_SIMULATE, ENGINE_BATCH)
ARRAY_ENGINES = (ENGINE_SIMULATE, ENGINE_BATCH)  # a run folder of arrays (SIGNALS_FILE), no bag


def engine_of(manifest: dict[str, Any]) -> str:
    """The engine a manifest names; a manifest without one is the graph's."""
    return str(manifest.get("engine", ENGINE_GRAPH))
RUN_LOCK = "run.lock"  # held (shared) by the orchestrator and the recorder while a run lives


MANIFEST_RESERVE = 16384  # bytes the early manifest keeps, so that a full disk can still take the last one


def write_manifest(run_dir: Path, manifest: dict[str, Any], reserve: int = 0) -> Path:
    """Write manifest.json atomically (a reader never sees half a file).

    reserve: pad the file to that many bytes (JSON allows trailing spaces). When the disk
    is full, a manifest that fits into the file already there overwrites it in place.
    """
    path = Path(run_dir) / MANIFEST
    text = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
    text += " " * max(0, reserve - len(text.encode()))
    tmp = path.with_suffix(".json.tmp")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        if err.errno != errno.ENOSPC or not path.exists() or path.stat().st_size < len(text.encode()):
            raise
        with open(path, "r+b") as f:  # blocks already allocated: no new space needed
            data = text.encode()
            f.write(data + b" " * (path.stat().st_size - len(data)))
    return path


def hold_run(run_dir: Path) -> int:
    """Mark the run as live for as long as the returned descriptor stays open."""
    fd = os.open(Path(run_dir) / RUN_LOCK, os.O_CREAT | os.O_RDWR | os.O_CLOEXEC, 0o644)
    fcntl.flock(fd, fcntl.LOCK_SH)
    return fd


def run_is_live(run_dir: Path) -> bool:
    """True while a process of the run (orchestrator or recorder) holds it."""
    return locks.held(Path(run_dir) / RUN_LOCK)


def run_folder(path: Path) -> Path:
    """A run folder, given the run folder or its bag folder."""
    path = Path(path)
    return path.parent if path.name == BAG_DIR and (path.parent / MANIFEST).is_file() else path


# The manifest's key for the window each step is scored over (s after the step, or to
# the next step of its axis): the recorder's metrics_window parameter, which analysis
# takes unless told otherwise (run_analysis.metrics).
METRICS_WINDOW = "metrics_window_s"
DEFAULT_METRICS_WINDOW = 15.0   # s: the paper's laws rise and settle within it, but Lyapunov's yaw

# The manifest's key for the plant's disturbance parameters that differ from their
# defaults (quad_plant.disturbances; {} for the paper's model, without aerodynamics).
DISTURBANCES = "disturbances"

BAG_DIGEST = "bag_sha256"  # the manifest's key: the SHA-256 of RUN/bag/bag.mcap, once closed


def bag_digest_of(bag_dir: Path) -> str | None:
    """The digest the run's manifest keeps for bag_dir's MCAP file; None if it keeps none
    (no manifest beside it, a run still live, a bag recorded before digests were kept)."""
    run_dir = Path(bag_dir).parent
    if not (run_dir / MANIFEST).is_file():
        return None
    try:
        return read_manifest(run_dir).get(BAG_DIGEST)
    except ValueError:
        return None  # a broken manifest is its reader's to report


def read_manifest(run_dir: Path) -> dict[str, Any]:
    """RUN/manifest.json; ValueError (one line) when it is a folder, not a regular file, not
    JSON or not an object (FileNotFoundError when there is none)."""
    path = Path(run_dir) / MANIFEST
    if path.exists() and not path.is_file():
        raise ValueError(f"{path}: not a regular file (a folder?); expected a run's manifest")
    try:
        manifest = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: not a run's manifest (JSON): {err}") from None
    if not isinstance(manifest, dict):
        raise ValueError(f"{path}: not a run's manifest: a JSON object expected, got "
                         f"{type(manifest).__name__}")
    if not isinstance(manifest.get("status", ""), str):   # "run 7 (finished)" was said
        raise ValueError(f"{path}: not a run's manifest: its status {manifest['status']!r} "
                         f"is not a word (finished, failed, diverged, ...)")
    return manifest
