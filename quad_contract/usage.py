"""The command lines' argument parser: a bad argument is one line and exit 2, as every
other bad input is (argparse prints a usage block of several lines first)."""

from __future__ import annotations

import argparse


class OneLineParser(argparse.ArgumentParser):
    """argparse.ArgumentParser whose errors are one line: ``error: ... (see PROG --help)``.
    Subcommands made with add_subparsers are of this class too."""

    def error(self, message: str):
        self.exit(2, f"error: {message} (see {self.prog} --help)\n")


def error_text(err: BaseException) -> str:
    """A CLI's one line for an error: an OSError (a folder where a file belongs, a symlink
    loop, no permission) names its file and the system's reason; the rest say themselves."""
    if isinstance(err, OSError) and not isinstance(err, FileNotFoundError) and err.strerror:
        where = f"{err.filename}: " if err.filename else ""
        return f"{where}{err.strerror.lower()}"
    return str(err)
