"""The contract's QoS against the profiles users bring, by rmw's own compatibility rule.

rclpy.qos.qos_check_compatible is rmw_dds_common's check, the one that decides whether
DDS matches a pair; it needs no process and no graph.
"""

import pytest
from rclpy.qos import (QoSCompatibility, QoSProfile, ReliabilityPolicy, qos_check_compatible,
                       qos_profile_sensor_data, qos_profile_system_default)

from quad_contract.ros import ADOPTING_QOS, LOCKSTEP_QOS, READER_QOS

DEFAULT = QoSProfile(depth=10)  # create_publisher(..., 10): rclpy's default profile
TRANSIENT = QoSProfile(depth=10, durability=LOCKSTEP_QOS.durability)
BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)


def compatible(pub, sub) -> bool:
    return qos_check_compatible(pub, sub)[0] != QoSCompatibility.ERROR


@pytest.mark.parametrize("reader", [DEFAULT, qos_profile_sensor_data, TRANSIENT,
                                    qos_profile_system_default])
def test_every_contract_publisher_matches_the_readers_users_write(reader):
    assert compatible(LOCKSTEP_QOS, reader)


@pytest.mark.parametrize("writer", [DEFAULT, TRANSIENT, LOCKSTEP_QOS])
def test_contract_readers_match_reliable_writers_of_either_durability(writer):
    assert compatible(writer, READER_QOS)


@pytest.mark.parametrize("writer", [BEST_EFFORT, DEFAULT, TRANSIENT, qos_profile_sensor_data])
def test_the_adopting_reader_matches_writers_of_either_reliability(writer):
    """ADOPTING_QOS itself, as the recorder subscribes with it: RELIABLE there would
    refuse a best-effort writer (the next test)."""
    assert compatible(writer, ADOPTING_QOS)


def test_a_best_effort_writer_needs_the_adopting_reader():
    assert not compatible(BEST_EFFORT, READER_QOS)
    assert not compatible(BEST_EFFORT, QoSProfile(depth=ADOPTING_QOS.depth,
                                                  reliability=ReliabilityPolicy.RELIABLE))


def test_the_old_contract_reader_refused_rclpys_default_writer():
    """The failure of issue 14: a transient-local reader never matches a volatile writer."""
    assert not compatible(DEFAULT, QoSProfile(depth=1000, durability=LOCKSTEP_QOS.durability))
