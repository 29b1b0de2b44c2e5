# Trajectory tracking (docs/scenarios.md): the rows of trajectory.csv beside this file,
# interpolated linearly; scored as tracking (RMS, peak error, IAE, ISE, ITAE per axis).
# python run_scenario.py none backstepping --scenario scenarios/studies/trajectory_tracking.yaml
quad_plant:
  ros__parameters:
    reference_shape: file
    reference_file: trajectory.csv
