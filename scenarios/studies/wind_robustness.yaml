# Wind robustness (docs/scenarios.md): the paper's steps at t = 1 s in a 3 m/s wind
# along x with moderate Dryden turbulence, a 2 m/s 1 - cos gust across it at t = 8 s
# and a 0.02 N m roll torque pulse of 0.1 s at t = 14 s. The drag coefficient is an
# assumption of ours (the paper's model has no aerodynamics): set yours.
# python run_scenario.py none backstepping --scenario scenarios/studies/wind_robustness.yaml
quad_plant:
  ros__parameters:
    drag_translational: [0.3, 0.3, 0.3]   # N s/m
    wind_velocity: [3.0, 0.0, 0.0]        # m/s, world
    turbulence: moderate
    turbulence_altitude: 10.0             # m
    gust_times: [8.0]                     # s
    gust_duration: 2.0                    # s
    gust_velocity: [0.0, 2.0, 0.0]        # m/s, world
    disturbance_times: [14.0]             # s
    disturbance_durations: [0.1]          # s
    disturbance_force: [0.0, 0.0, 0.0]    # N, world
    disturbance_torque: [0.02, 0.0, 0.0]  # N m, body
