# Frequency sweep (docs/scenarios.md): a 0.05 rad logarithmic chirp on roll from 0.1 to
# 10 Hz over 40 s, hovering at 1 m; then python -m run_analysis bode RUN.
# Its 42 s need --duration 42 (a scenario file does not name the run's length):
# python run_scenario.py none backstepping --duration 42 --scenario scenarios/studies/frequency_sweep.yaml
quad_plant:
  ros__parameters:
    reference_shape: chirp
    reference_offset: [0.0, 0.0, 0.0, 1.0]
    reference_amplitude: [0.05, 0.0, 0.0, 0.0]
    reference_start: 2.0
    reference_chirp_frequencies: [0.1, 10.0]   # Hz
    reference_chirp_time: 40.0                 # s
