# Shared set-up of every run (ROS 2 parameter YAML; any node loads it with --params-file).
# Units: SI. Frames: world z up (REP 103), body FLU, Z-Y-X Euler angles.
/**:
  ros__parameters:
    duration: 20.0            # s, simulated
    control_period: 0.01      # s, 100 Hz lockstep; a multiple of physics_step
    # How the plant advances simulated time: lockstep (deterministic), stepped or
    # wallclock (docs/interfaces.md, "Which clock mode for which controller").
    clock_mode: lockstep
    # Vehicle: the paper's Table 1 (OS4). Read by the plant and the model-based laws.
    mass: 0.65                # kg
    gravity: 9.81             # m/s^2
    arm_length: 0.23          # m
    thrust_coeff: 3.13e-5     # N s^2 (Table 1 prints 3.13)
    drag_coeff: 7.5e-7        # N m s^2
    inertia_x: 7.5e-3         # kg m^2
    inertia_y: 7.5e-3         # kg m^2
    inertia_z: 1.3e-2         # kg m^2
    rotor_inertia: 6.5e-5     # kg m^2
    max_rotor_speed: 1000.0   # rad/s
    max_torque: 0.15          # N m, limit on each of U2, U3, U4

quad_plant:
  ros__parameters:
    physics_step: 0.001       # s, RK4
    initial_position: [0.0, 0.0, 0.0]
    initial_velocity: [0.0, 0.0, 0.0]
    initial_euler: [0.0, 0.0, 0.0]
    initial_euler_rates: [0.0, 0.0, 0.0]
    # Step references: value i holds from reference_times[i].
    reference_times: [0.0, 1.0]       # s
    reference_roll: [0.0, 0.1]        # rad
    reference_pitch: [0.0, 0.1]       # rad
    reference_yaw: [0.0, 0.1]         # rad
    reference_altitude: [0.0, 1.0]    # m
    lockstep_timeout: 10.0            # s of wall time to wait for a step's command

# The controller, the noise injector and the recorder work from message stamps only and
# never read their clock, so they do not follow /clock (use_sim_time would cost each of
# them a callback per step). A node of yours that does read its clock sets it true.
controller:
  ros__parameters:
    use_sim_time: false

noise_injector:
  ros__parameters:
    use_sim_time: false

metrics_recorder:
  ros__parameters:
    use_sim_time: false
