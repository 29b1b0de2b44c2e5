# The paper's noise as printed: "0.01 power" on every channel of the controller output,
# the torques U2..U4 included. At Ts = 0.1 s that is RMS 0.32 N m on each torque, twice
# the 0.15 N m limit, so expect runs to diverge (docs/noise.md, "Default levels and why").
# Merged over the noise scenario by --noise-level as_printed.
noise_injector:
  ros__parameters:
    power: [0.01, 0.01, 0.01, 0.01]
