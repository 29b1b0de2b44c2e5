# PX4 v1.16.0 VehicleThrustSetpoint (px4_msgs 392e831, BSD-3-Clause): fields and constants only.
uint64 timestamp
uint64 timestamp_sample
float32[3] xyz
