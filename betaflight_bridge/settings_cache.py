"""The firmware's configured settings (eeprom.bin and the CLI transcript), kept per
firmware binary and CLI session, so that a run whose settings were made before skips
the configuring boot (no rclpy).

Configuring is deterministic: the same binary given the same CLI lines saves the same
eeprom.bin (two runs compared byte for byte). The key is a digest of both; a run copies
the kept files into its firmware's working folder, so the run folder still holds them.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

FILES = ("eeprom.bin", "cli.txt")


def cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "quadsil" / "betaflight"


def key(binary: Path, session: list[str]) -> str:
    """The digest of the binary's bytes and the CLI session's lines."""
    h = hashlib.sha256(binary.read_bytes())
    h.update("\n".join(session).encode())
    return h.hexdigest()[:32]


def restore(digest: str, workdir: Path, root: Path | None = None) -> bool:
    """Copy the kept settings into workdir; False when none are kept for digest."""
    kept = (root or cache_dir()) / digest
    if not all((kept / name).is_file() for name in FILES):
        return False
    for name in FILES:
        shutil.copyfile(kept / name, workdir / name)
    return True


def store(digest: str, workdir: Path, root: Path | None = None) -> None:
    """Keep workdir's settings under digest: whole or not at all (a rename), so runs side
    by side never read a half-written copy. A cache that cannot be written is skipped."""
    folder = root or cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        staged = folder / f".{digest}.{os.getpid()}"
        staged.mkdir()
        for name in FILES:
            shutil.copyfile(workdir / name, staged / name)
        try:
            os.rename(staged, folder / digest)
        except OSError:   # another run kept the same settings first
            shutil.rmtree(staged, ignore_errors=True)
    except OSError:
        pass
