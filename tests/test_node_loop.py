"""quad_contract.ros.run, the loop every node runs in: a signal ends it between callbacks."""

import signal
import subprocess
import sys
import textwrap

import pytest

from quadsil.orchestration.children import BOOKKEEPING

from conftest import REPO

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
