"""python port_holder.py tcp|udp PORT PROGRAM ...: PROGRAM run while this process holds
127.0.0.1:PORT, as another program on the machine would; exits with PROGRAM's code.

Run it in a network namespace of its own (betaflight_bridge.netns.command), so that the
port it holds is no other test's: the Betaflight firmware's ports are fixed.
"""

import socket
import subprocess
import sys


def main(kind: str, port: str, *argv: str) -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM if kind == "tcp"
                       else socket.SOCK_DGRAM) as held:
        held.bind(("127.0.0.1", int(port)))
        if kind == "tcp":
            held.listen()
        return subprocess.run(argv).returncode


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
