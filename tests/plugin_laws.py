"""Plug-in laws that break the law interface in ways only a first call shows (test_cli.py)."""
from quad_contract.params import Param


class ClashingLaw:
    PARAMS = [Param("mass", 1.0, "a gain named like the controller node's own mass")]

    def __init__(self, gains, vehicle):
        pass

    def compute(self, measurement, reference):
        return (6.4, 0.0, 0.0, 0.0)


class FiveValuesLaw(ClashingLaw):
    PARAMS = []

    def compute(self, measurement, reference):
        return (6.4, 0.0, 0.0, 0.0, 1.0)


class TextLaw(ClashingLaw):
    """Answers with texts that float() would read: a command is numbers."""
    PARAMS = []

    def compute(self, measurement, reference):
        return ("6.4", "0", "0", "0")


class RaisingLaw(FiveValuesLaw):
    def compute(self, measurement, reference):
        return (1 / 0, 0.0, 0.0, 0.0)


# Laws that misbehave in compute (issue 25): each ran in the orchestrator and hung the run,
# printed a traceback, ended it with exit 0 and no word, or left a process behind.
class SleepingLaw(FiveValuesLaw):
    def compute(self, measurement, reference):
        import time
        time.sleep(3600)


class InterruptingLaw(FiveValuesLaw):
    def compute(self, measurement, reference):
        raise KeyboardInterrupt


class ExitingLaw(FiveValuesLaw):
    def compute(self, measurement, reference):
        import sys
        sys.exit(0)


class HardExitingLaw(FiveValuesLaw):
    def compute(self, measurement, reference):
        import os
        os._exit(0)


class ForkingLaw(FiveValuesLaw):
    """Leaves a sleeping grandchild in a session of its own (a daemon's double fork)."""

    def compute(self, measurement, reference):
        import os
        import time
        middle = os.fork()
        if middle == 0:
            os.setsid()
            if os.fork() == 0:
                time.sleep(3600)
            os._exit(0)
        os.waitpid(middle, 0)  # the middle process has exited: the sleeper is an orphan
        return (6.4, 0.0, 0.0, 0.0)


class LateInterruptingLaw(FiveValuesLaw):
    """Behaves at rest, raises KeyboardInterrupt in the node at t = 0.5 s."""

    def compute(self, measurement, reference):
        if measurement.t >= 0.5:
            raise KeyboardInterrupt
        return (6.4, 0.0, 0.0, 0.0)


class StoppingLaw(FiveValuesLaw):
    """Answers every state, then has its own node stopped (SIGTERM) at the last one."""

    PARAMS = [Param("stopping.at", 1.0, "s: the simulated time of the last state", "s")]

    def __init__(self, gains, vehicle):
        self.at = gains["stopping.at"]

    def compute(self, measurement, reference):
        import os
        import signal
        if measurement.t >= self.at - 1e-9:
            os.kill(os.getpid(), signal.SIGTERM)  # handled once this command is out
        return (6.4, 0.0, 0.0, 0.0)


class LateForkingLaw(FiveValuesLaw):
    """At t = 0.5 s, leaves a sleeper in a session of its own and writes its pid to a file."""

    PARAMS = [Param("forking.pid_file", "", "where to write the sleeper's pid")]

    def __init__(self, gains, vehicle):
        self.pid_file = gains["forking.pid_file"]
        self.forked = False

    def compute(self, measurement, reference):
        import os
        import time
        if measurement.t >= 0.5 and not self.forked and self.pid_file:
            self.forked = True
            if os.fork() == 0:
                os.setsid()
                if os.fork() == 0:
                    with open(self.pid_file, "w") as f:
                        f.write(str(os.getpid()))
                    time.sleep(3600)
                os._exit(0)
        return (6.4, 0.0, 0.0, 0.0)


class LateRaisingLaw(FiveValuesLaw):
    """Behaves at rest, raises ZeroDivisionError at t = 0.5 s."""

    def compute(self, measurement, reference):
        if measurement.t >= 0.5:
            return (1 / 0, 0.0, 0.0, 0.0)
        return (6.4, 0.0, 0.0, 0.0)


class LateSleepingLaw(FiveValuesLaw):
    """Behaves at rest, sleeps an hour in compute at t = 0.5 s."""

    def compute(self, measurement, reference):
        import time
        if measurement.t >= 0.5:
            time.sleep(3600)
        return (6.4, 0.0, 0.0, 0.0)


class LateCrashingLaw(FiveValuesLaw):
    """Behaves at rest; at t = 0.5 s its process ends at once (os._exit(3))."""

    def compute(self, measurement, reference):
        import os
        if measurement.t >= 0.5:
            os._exit(3)
        return (6.4, 0.0, 0.0, 0.0)


class LateSegfaultingLaw(FiveValuesLaw):
    """Behaves at rest; at t = 0.5 s its process dies of SIGSEGV."""

    def compute(self, measurement, reference):
        import os
        import signal
        if measurement.t >= 0.5:
            os.kill(os.getpid(), signal.SIGSEGV)
        return (6.4, 0.0, 0.0, 0.0)
