"""quad_contract.ros.run, the loop every node runs in: a signal ends it between callbacks."""

import signal
import subprocess
import sys
import textwrap

import pytest

from quadsil.graph.children import BOOKKEEPING

from helpers.cli import REPO

pytestmark = pytest.mark.graph  # starts ROS processes or the CLI

# The callback signals its own process, then goes on: a KeyboardInterrupt raised at the
# next line (what rclpy's handlers make Python do) would cut it short, as it once cut
# the recorder between taking a message and writing it.
NODE = textwrap.dedent("""
    import os, sys
    from rclpy.node import Node
    from std_msgs.msg import String
    from quad_contract.params import EXECUTOR_PARAM
    from quad_contract.ros import declare, run

    SIG = int(sys.argv[1])

    class SignalsItself(Node):
        def __init__(self):
            super().__init__("signals_itself")
            declare(self, [EXECUTOR_PARAM])
            self.pub = self.create_publisher(String, "signals_itself", 10)
            self.create_timer(0.001, self.on_timer)

        def on_timer(self):
            os.kill(os.getpid(), SIG)
            total = sum(k * k for k in range(10_000))  # many bytecode boundaries
            self.pub.publish(String(data=str(total)))  # the context is still valid
            print("callback finished", flush=True)

        def close(self):
            print("closed", flush=True)

    sys.exit(run(SignalsItself, ["--ros-args", "-p", f"executor:={sys.argv[2]}"]))
""")


@pytest.mark.parametrize("executor", ["events", "single"])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_lets_the_running_callback_finish_then_closes_the_node(sig, executor):
    done = subprocess.run([sys.executable, "-c", NODE, str(int(sig)), executor], cwd=REPO,
                          capture_output=True, text=True, timeout=60)
    lines = [line for line in done.stdout.splitlines()
             if not line.startswith(BOOKKEEPING)]
    assert (done.returncode, lines) == (0, ["callback finished", "closed"]), done.stderr


# A node that publishes once, then ends by itself (its done future) or by a signal to its
# own process. Its publishers' readers never acknowledge (as a killed reader): each wait
# takes its whole timeout, on a clock of the test's that only the waits move.
LEAVING_NODE = textwrap.dedent("""
    import os, signal, sys, types
    from rclpy.node import Node
    from rclpy.publisher import Publisher
    from rclpy.task import Future
    from std_msgs.msg import String
    from quad_contract import ros
    from quad_contract.params import EXECUTOR_PARAM

    now = [0.0]
    ros.time = types.SimpleNamespace(monotonic=lambda: now[0])

    def never_acknowledged(self, timeout):
        now[0] += timeout.nanoseconds * 1e-9
        print(f"acks awaited {timeout.nanoseconds * 1e-9:g} s", flush=True)
        return False

    Publisher.wait_for_all_acked = never_acknowledged
    print(f"flush_s {ros.FLUSH_S:g} s", flush=True)

    class Leaves(Node):
        def __init__(self):
            super().__init__("leaves")
            ros.declare(self, [EXECUTOR_PARAM])
            self.done = Future()
            self.pubs = [self.create_publisher(String, name, 10) for name in ("a", "b")]
            self.create_timer(0.001, self.on_timer)

        def on_timer(self):
            for pub in self.pubs:
                pub.publish(String(data="last"))
            if sys.argv[1] == "signal":
                os.kill(os.getpid(), signal.SIGINT)
            elif not self.done.done():
                self.done.set_result(0)

    sys.exit(ros.run(Leaves, ["--ros-args", "-p", "executor:=events"]))
""")


def test_a_node_that_ends_by_itself_waits_flush_s_in_all_for_acknowledgements():
    # One deadline for all its publishers (a, b, rclpy's /rosout and /parameter_events):
    # FLUSH_S each made a plant wait 2 s for its killed controller.
    flush_s, waits = leaving_node_waits("done")
    assert len(waits) >= 2 and sum(waits) == pytest.approx(flush_s), waits


def test_a_node_stopped_by_a_signal_waits_for_no_acknowledgement():
    # Stopped with the run, its readers too; one of them may have been killed.
    assert leaving_node_waits("signal")[1] == []


def leaving_node_waits(ending: str) -> tuple[float, list[float]]:
    """FLUSH_S, and the timeouts that LEAVING_NODE's publishers waited with, in order (s)."""
    done = subprocess.run([sys.executable, "-c", LEAVING_NODE, ending], cwd=REPO,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    said = {}
    for line in done.stdout.splitlines():
        if line.startswith(("flush_s ", "acks awaited ")):
            said.setdefault(line.split()[0], []).append(float(line.split()[-2]))
    return said["flush_s"][0], said.get("acks", [])
