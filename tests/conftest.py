"""Fixtures, and the hooks of the suite's plug-ins (tests/helpers/): every process a test
starts stays on loopback, in its own domain. What tests import lives in tests/helpers/."""

import os
import sys
from pathlib import Path

import pytest

from helpers.ci_skips import pytest_runtest_makereport  # noqa: F401  (no skip in CI)
from helpers.scheduling import SESSION, pytest_runtest_protocol  # noqa: F401  (`alone`)
from helpers.session import pytest_configure, pytest_unconfigure  # noqa: F401
from quad_contract import threads
from quad_contract import shm

# Anything this test process itself starts stays on loopback, away from the default domain.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", "101")
if os.environ.get("PYTEST_XDIST_WORKER"):  # gw0, gw1, ...: each worker a domain of its own
    os.environ["ROS_DOMAIN_ID"] = str(101 + int(os.environ["PYTEST_XDIST_WORKER"][2:]))
os.environ.pop("ROS_STATIC_PEERS", None)


@pytest.fixture(scope="session")
def runs_dir(tmp_path_factory) -> Path:
    """Runs that tests share, in the session's root, so that every worker sees the same."""
    base = tmp_path_factory.getbasetemp()  # under xdist, ROOT/popen-gwN
    out = (base.parent if SESSION else base) / "runs"
    out.mkdir(exist_ok=True)
    return out


@pytest.fixture
def result_cache(request):
    """pytest's cache for kept(); None with -p no:cacheprovider."""
    return getattr(request.config, "cache", None)


@pytest.fixture(autouse=True)
def close_figures():
    """Figure tests replace figures.save (which closes a figure) to look at what was drawn:
    close whatever they left open, so figures do not pile up across the suite."""
    yield
    pyplot = sys.modules.get("matplotlib.pyplot")
    if pyplot is not None:
        pyplot.close("all")


@pytest.fixture(autouse=True)
def no_dds_thread_left_in_this_process():
    """A test that makes a ROS participant in the pytest process does it in a child
    (in_forked_child): Fast DDS keeps a watchdog thread (dds.shm.wdog) for the rest of
    the process, after which this process may not fork, and the runs of the later tests
    in it (quadsil.run, quadsil.campaign) start every node as a fresh interpreter."""
    before = threads.dds_threads()
    yield
    left = threads.dds_threads() - before
    assert not left, f"this test left DDS threads in the pytest process: {sorted(left)}"


@pytest.fixture(scope="session", autouse=True)
def no_shared_memory_left_behind():
    """Remove the Fast DDS segments (/dev/shm) that processes killed by the tests left:
    a run removes its own nodes', but a watcher or a user's node that a test kills
    (stop(), after its grace) leaves 2 files, for ever; a whole suite left 442 segments. Only segments
    made meanwhile whose owner is dead go (shm.remove_dead), so another worker's or
    another program's live ones stay."""
    before = shm.segments()
    yield
    shm.remove_dead(before)
