"""Parameter specs of the noise injector (pure, no rclpy)."""

from noise_injector.colored import COLOR_EXPONENTS, DEFAULT_CORNER_HZ
from quad_contract.params import Param

NOISE_COLORS = ("none",) + tuple(COLOR_EXPONENTS)

NOISE_PARAMS = [
    Param("color", "none", "noise color added to the controller output",
          choices=NOISE_COLORS),
    Param("sample_time", 0.1, "noise sample time Ts; each value is held for Ts", "s",
          strictly_positive=True, high=10.0),
    Param("power", [0.01, 1e-6, 1e-6, 1e-6],
          "Simulink-style noise power P per channel (thrust, roll, pitch, yaw torque); "
          "every color gets RMS sqrt(P / Ts)", "N^2 s, (N m)^2 s", length=4, low=0.0, high=100.0),
    Param("injection", "actuator", "where noise is added: the controller output (the "
          "paper's set-up), the state fed back to the controller, or both",
          choices=("actuator", "sensor", "both")),
    Param("sensor_power", [1.0e-6, 1.0e-6, 1.0e-6, 1.0e-5],
          "noise power P per measured channel (roll, pitch, yaw, z) with sensor injection; "
          "RMS sqrt(P / Ts)", "rad^2 s, m^2 s", length=4, low=0.0, high=1.0),
    # Sensor errors beyond the noise (sensor injection; noise_injector/sensor_errors.py),
    # each per measured channel roll, pitch, yaw (rad) and z (m); 0 sets none.
    Param("sensor_bias", [0.0, 0.0, 0.0, 0.0], "constant error added to each measured "
          "channel (roll, pitch, yaw, z)", "rad, m", length=4, low=-1.0, high=1.0),
    Param("sensor_random_walk", [0.0, 0.0, 0.0, 0.0], "random-walk error of each measured "
          "channel: its standard deviation after 1 s", "rad/sqrt(s), m/sqrt(s)", length=4,
          low=0.0, high=1.0),
    Param("sensor_delay", 0.0, "the state the controller is given is this old (whole "
          "control periods)", "s", low=0.0, high=1.0),
    Param("sensor_quantum", [0.0, 0.0, 0.0, 0.0], "each measured channel is rounded to a "
          "multiple of this", "rad, m", length=4, low=0.0, high=1.0),
    Param("corner_frequency", DEFAULT_CORNER_HZ,
          "low-frequency corner of the 1/f^alpha colors (kernel length 1/(f Ts))", "Hz",
          low=1e-3, high=1e3),
    Param("seed", 0, "run seed; each channel gets its own stream from it", low=0),
]

SENSOR_CHANNEL_OFFSET = 4  # seed streams 0-3 are the actuator channels, 4-7 the sensor ones
