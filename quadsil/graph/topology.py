"""The graph a run needs: each topic and who publishes and subscribes it, and the checks
that it is connected (pure, no rclpy: the checks take counts or rclpy's answers)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable
from quad_contract.stepping import LOCKSTEP, WALLCLOCK
from quad_contract import topics
from quad_contract.ros import UNKNOWN_NODE, endpoint_key
from quadsil.scenario.files import EXTERNAL, Scenario


def sensor_noise_on(scenario: Scenario) -> bool:
    return scenario.value(topics.NOISE_NODE, "injection") in ("sensor", "both")


OUTSIDE = "external"  # an endpoint of a node the run did not start


# s of wall time a run stays ready before its first step when a node from outside
# publishes into it. Our readers report their side of every match, but the outside
# writer's side is out of sight, and a volatile writer (rclpy's default) drops what it
# publishes before it has matched a reader. Its side follows ours by one discovery
# message: milliseconds, and under 0.5 s with two CPU hogs on two cores. Beside a
# whole test suite on 2 cores it can take longer than 0.5 s, and a timer node's first
# commands would never reach the recorder: the run would end incomplete.
OUTSIDE_WRITER_GRACE = 1.0


@dataclass(frozen=True)
class Edge:
    """A topic of the run and the nodes that must publish and subscribe it."""

    topic: str
    publishers: tuple[str, ...]
    subscribers: tuple[str, ...]


def graph(scenario: Scenario) -> list[Edge]:
    """Every topic the run needs matched before its first step, and by whom.

    An external controller must read the state and publish commands; /quad/reference is
    the recorder's only, since a flight stack may bring its own setpoints.
    """
    external = scenario.controller == EXTERNAL
    stack = topics.FLIGHT_STACKS.get(scenario.controller)
    joined = stack is not None and bool(stack.outside)   # an offboard node: its own setpoints
    controller = OUTSIDE if external else topics.CONTROLLER_NODE
    plant, noise, recorder = topics.PLANT_NODE, topics.NOISE_NODE, topics.RECORDER_NODE
    sensor = sensor_noise_on(scenario)
    lockstep = scenario.clock_mode() == LOCKSTEP
    edges = [
        Edge(topics.STATE, (plant,), (noise, recorder) if sensor else (controller, recorder)),
        Edge(topics.REFERENCE, (plant,),
             (recorder,) if external or joined else (controller, recorder)),
        Edge(topics.CLOCK, (plant,), (recorder,) if lockstep else (noise, recorder)),
        Edge(topics.WRENCH_COMMAND, (controller,), (noise, recorder)),
        Edge(topics.WRENCH_NOISE, (noise,), (recorder,)),
        Edge(topics.WRENCH_APPLIED, (noise,), (plant, recorder)),
        Edge(topics.ROTOR_SPEEDS, (plant,), (recorder,)),
        Edge(topics.RUN_STATUS, (plant,), (recorder,)),
    ]
    if sensor:
        edges += [Edge(topics.STATE_MEASURED, (noise,), (controller, recorder)),
                  Edge(topics.STATE_NOISE, (noise,), (recorder,))]
    if not lockstep:
        edges.append(Edge(topics.STEP_TIMING, (plant,), (recorder,)))
    if joined:
        edges += [Edge(topics.PX4_ODOMETRY, (controller,), (recorder,)),
                  Edge(topics.PX4_OFFBOARD_MODE, (OUTSIDE,), (recorder,))]
    if scenario.clock_mode() != WALLCLOCK:
        edges.append(Edge(topics.RECORDED, (recorder,), (plant,)))
    return edges


def node_arguments(scenario: Scenario) -> dict[str, list[str]]:
    """Extra ROS arguments per node: with sensor noise the controller reads the noisy state."""
    if sensor_noise_on(scenario):
        return {topics.CONTROLLER_NODE: ["-r", f"{topics.STATE}:={topics.STATE_MEASURED}"]}
    return {}


def first_missing(node, edges: list[Edge]) -> str:
    """The first endpoint not yet in the graph, or '' when all are."""
    for edge in edges:
        have_pubs, have_subs = node.count_publishers(edge.topic), node.count_subscribers(edge.topic)
        pubs, subs = len(edge.publishers), len(edge.subscribers)
        if have_pubs < pubs or have_subs < subs:
            return f"{edge.topic} ({have_pubs}/{pubs} publishers, {have_subs}/{subs} subscribers)"
    return ""


def unmatched(edges: list[Edge], reports: dict[str, dict[str, str]],
              peers: Callable[[str, str], int]) -> str:
    """The first endpoint of ours not matched with all its peers, or '' (pure).

    reports: each node's newest heartbeat values ('pub TOPIC' / 'sub TOPIC': matched
    count); peers(kind, topic): how many endpoints of the other kind the graph shows.
    """
    for edge in edges:
        for kind, owners, other in (("pub", edge.publishers, edge.subscribers),
                                    ("sub", edge.subscribers, edge.publishers)):
            need = max(len(other), peers(kind, edge.topic))
            for owner in owners:
                if owner == OUTSIDE:
                    continue
                have = int(reports.get(owner, {}).get(endpoint_key(kind, edge.topic), 0))
                if have < need:
                    side = "subscribers" if kind == "pub" else "publishers"
                    return f"{owner}'s {kind} {edge.topic} (matched {have}/{need} {side})"
    return ""


def qos_mismatch(node, edges: list[Edge]) -> str:
    """A one-line report of the first publisher/subscriber pair whose QoS never matches."""
    from rclpy.qos import QoSCompatibility, qos_check_compatible

    for edge in edges:
        subscriptions = node.get_subscriptions_info_by_topic(edge.topic)
        for pub in node.get_publishers_info_by_topic(edge.topic):
            for sub in subscriptions:
                if UNKNOWN_NODE in (pub.node_name, sub.node_name):
                    continue  # rmw learns an endpoint before its node's name: report once named
                verdict, reason = qos_check_compatible(pub.qos_profile, sub.qos_profile)
                if verdict == QoSCompatibility.ERROR:
                    return (f"QoS mismatch on {edge.topic}: {pub.node_name} publishes "
                            f"{_qos_text(pub.qos_profile)} and {sub.node_name} subscribes "
                            f"{_qos_text(sub.qos_profile)}; they never match "
                            f"({reason.strip(' ;')})")
    return ""


def _qos_text(qos) -> str:
    return f"{qos.reliability.name} + {qos.durability.name}"
