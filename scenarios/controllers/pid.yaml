# PID, Eqs. 24-27 with Table 2's gains, order: altitude, roll, pitch, yaw.
controller:
  ros__parameters:
    law: pid
    pid.kp: [0.82, 0.12, 0.14, 0.13]
    pid.ki: [1.0, 0.05, 0.07, 0.05]
    pid.kd: [1.65, 0.06, 0.08, 0.1]
    pid.derivative: measurement   # or "error" for Eq. 23 literally (derivative kick)
