"""The command lines' argument parser: a bad argument is one line and exit 2, as every
other bad input is (argparse prints a usage block of several lines first)."""

from __future__ import annotations

import argparse


class OneLineParser(argparse.ArgumentParser):
    """argparse.ArgumentParser whose errors are one line: ``error: ... (see PROG --help)``.
    Subcommands made with add_subparsers are of this class too."""

    def error(self, message: str):
        self.exit(2, f"error: {message} (see {self.prog} --help)\n")
