# No noise: the clean baseline.
# Added to the controller output (U1 N, U2..U4 N m); see docs/noise.md for the levels.
noise_injector:
  ros__parameters:
    color: none
    sample_time: 0.1                      # s, each value held for Ts (the paper's 0.1 s)
    power: [0.01, 1.0e-6, 1.0e-6, 1.0e-6]  # P per channel: RMS = sqrt(P / Ts) for every color
    corner_frequency: 0.02                # Hz, low-frequency corner of the 1/f^alpha colors
    seed: 0
