"""Compiled modules kept in pytest's cache: a pytest plug-in (tests/conftest.py loads it)."""

import os
import sys

from helpers import forked_cli


def pytest_configure(config):
    """Compiled modules kept in pytest's cache, for the tests and the processes they start.

    This machine sets PYTHONDONTWRITEBYTECODE, so every worker compiled the test modules
    (their rewritten asserts) and ours in each session: 2 s of each worker's collection.
    Each run's CLI compiled ours again too, 0.13 CPU-s of a run's 2.7. The prefix keeps
    the bytecode out of the source tree, as that setting does; the processes the tests
    start write and read it there, as a default Python would beside the sources. Without
    the cache plug-in (-p no:cacheprovider), nothing changes.
    """
    if sys.dont_write_bytecode and getattr(config, "cache", None) is not None:
        prefix = str(config.cache.mkdir("pycache"))
        sys.pycache_prefix, sys.dont_write_bytecode = prefix, False
        os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
        os.environ["PYTHONPYCACHEPREFIX"] = prefix


def pytest_unconfigure(config):
    forked_cli.stop_server()
