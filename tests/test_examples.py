"""The example controllers' own code, without ROS processes (core)."""

import rclpy

from examples import os4_backstepping


class FakePublisher:
    def __init__(self, calls: list[str]) -> None:
        self.calls = calls

    def wait_for_all_acked(self, timeout) -> bool:
        self.calls.append(f"acked within {timeout.nanoseconds / 1e9:g} s")
        return True


class FakeNode:
    """What spin_until_run_ends uses of a node: its subscription, publishers and end."""

    def __init__(self) -> None:
        self.calls: list[str] = []
        self.publishers = [FakePublisher(self.calls)]
        self.on_status = None

    def create_subscription(self, kind, topic, callback, depth):
        self.on_status = callback

    def destroy_node(self) -> None:
        self.calls.append("destroyed")

    def get_logger(self):
        return self

    def info(self, text: str) -> None:
        self.calls.append(text)


def test_an_example_lets_its_readers_take_the_last_command_before_it_leaves(monkeypatch):
    """The bag must hold the external controller's last command: it leaves only once
    its readers have taken it."""
    node = FakeNode()
    monkeypatch.setattr(rclpy, "ok", lambda: True)
    monkeypatch.setattr(rclpy, "try_shutdown", lambda: None)
    monkeypatch.setattr(rclpy, "spin_once", lambda n, timeout_sec: n.on_status(
        type("Status", (), {"message": "finished"})()))
    assert os4_backstepping.spin_until_run_ends(node) == 0
    assert node.calls == [f"acked within {os4_backstepping.FLUSH_S:g} s", "destroyed",
                          "run ended: finished"]
