"""The command lines' argument parser: a bad argument is one line and exit 2, as every
other bad input is (argparse prints a usage block of several lines first)."""

from __future__ import annotations

import argparse
import re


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


# What a user types for a number: ASCII digits, as ROS's parameter parser reads them.
# Python's float() and int() also take "1_0" (10) and other scripts' digits ("٣", 3),
# which ran a 10 s run for --duration 1_0 and seed 3 for --seed ٣.
_DECIMAL = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|[+-]?(?:inf|nan)",
                      re.IGNORECASE)
_INTEGER = re.compile(r"[+-]?[0-9]+")


def decimal(text: str) -> float:
    """argparse type: a number in ASCII digits (range checks come after)."""
    if not _DECIMAL.fullmatch(text):
        raise argparse.ArgumentTypeError(f"{text!r} is not a number in digits 0-9 (e.g. 10, "
                                         f"2.5 or 1e-3)")
    return float(text)


def integer(text: str) -> int:
    """argparse type: a whole number in ASCII digits."""
    if not _INTEGER.fullmatch(text):
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number in digits 0-9")
    return int(text)
