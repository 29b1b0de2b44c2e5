"""A plug-in law is tried in a process of its own: whatever it does, one bounded line."""

import os
import time

import pytest

from quad_controllers.laws import LawError
from quad_contract.vehicle import VEHICLE_PARAMS
from quadsil.scenario.law_probe import LawProbe, descendants

pytestmark = pytest.mark.graph  # starts processes

VEHICLE = {p.name: p.default for p in VEHICLE_PARAMS}


@pytest.mark.parametrize("law, said", [
    ("SleepingLaw", "its first command at rest did not end within 1 s"),
    ("InterruptingLaw", "its first command at rest raised KeyboardInterrupt"),
    ("ExitingLaw", "its first command at rest called sys.exit(0)"),
    ("HardExitingLaw", "its first command at rest ended its process (exit code 0) without a word"),
    ("ForkingLaw", "its first command at rest started 1 process(es)"),  # the orphan alone
])
def test_a_misbehaving_law_ends_its_probe_bounded_with_one_line_naming_it(law, said):
    name = f"tests.plugin_laws:{law}"
    began = time.monotonic()
    with pytest.raises(LawError) as caught, LawProbe(name, command_timeout=1.0) as probe:
        assert probe.params() == []
        probe.first_command({}, VEHICLE)
    message = str(caught.value)
    assert message.startswith(f"plug-in law {name!r}: ") and said in message, message
    assert "\n" not in message
    assert time.monotonic() - began < 10
    assert probe.proc.poll() is not None and not descendants(probe.proc.pid)
    if law == "ForkingLaw":  # the orphan in its own session was found and killed too
        pids = [int(p) for p in message.split("(pid ")[1].split(")")[0].split(", ")]
        for pid in pids:
            with pytest.raises(ProcessLookupError):
                os.kill(pid, 0)


def test_a_law_that_behaves_gives_its_params_and_passes():
    with LawProbe("examples.pd_law:PDLaw") as probe:
        names = [p.name for p in probe.params()]
        assert names and all(n.startswith("pd.") for n in names)
        probe.first_command({p.name: p.default for p in probe.params()}, VEHICLE)
    assert probe.proc.wait() == 0


def test_an_import_that_hangs_is_bounded(tmp_path, monkeypatch):
    (tmp_path / "hanging_module.py").write_text("import time\ntime.sleep(3600)\n")
    monkeypatch.setenv("PYTHONPATH", f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    monkeypatch.setattr("quadsil.scenario.law_probe.IMPORT_TIMEOUT", 1.0)
    with pytest.raises(LawError, match="importing 'hanging_module' did not end within 1 s"):
        with LawProbe("hanging_module:Law") as probe:
            probe.params()
