# PX4 v1.16.0 OffboardControlMode (px4_msgs 392e831, BSD-3-Clause): fields and constants only.
uint64 timestamp
bool position
bool velocity
bool acceleration
bool attitude
bool body_rate
bool thrust_and_torque
bool direct_actuator
