"""The one error of a run that started and did not finish (pure; light to import)."""

from __future__ import annotations

from pathlib import Path


class RunError(RuntimeError):
    """A run that started but did not finish: the one line the CLI prints, and its folder
    (``run_dir``, for ``quadsil.load``; None until the orchestrator names it)."""

    def __init__(self, message: str, run_dir: Path | str | None = None) -> None:
        super().__init__(message)
        self.run_dir = Path(run_dir) if run_dir is not None else None
