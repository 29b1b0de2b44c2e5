"""Under CI=true a skipped test fails: CI installs every extra (the firmware, px4_msgs,
numba, pandas) on a machine with namespaces and tmpfs, so a skip there means that an
install step or the machine broke, not that the test does not apply. A pytest plug-in
(tests/conftest.py loads its hook)."""

import os

import pytest


def skips_fail() -> bool:
    return os.environ.get("CI") == "true"


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    report = yield
    if report.skipped and skips_fail() and not hasattr(report, "wasxfail"):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else report.longrepr
        report.outcome = "failed"
        report.longrepr = f"skipped under CI=true, where nothing may be: {reason}"
    return report
