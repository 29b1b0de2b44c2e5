# PX4 v1.16.0 VehicleRatesSetpoint (px4_msgs 392e831, BSD-3-Clause): fields and constants only.
uint32 MESSAGE_VERSION = 0
uint64 timestamp
float32 roll
float32 pitch
float32 yaw
float32[3] thrust_body
bool reset_integral
