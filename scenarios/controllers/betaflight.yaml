# Betaflight 4.6 SITL (a real flight firmware) in the controller's place, behind the
# bridge betaflight_bridge (docs/flight_stacks.md). Needs the extra:
# python -m pip install -e '.[betaflight]'
# The run's clock mode is common.yaml's lockstep: the firmware's lockstep build
# (python -m quadsil install-betaflight-lockstep) answers each state stamped with
# simulated time. --clock wallclock runs the stock build on its own clock instead.

controller:
  ros__parameters:
    # Found with benchmarks/betaflight_tune.py --grid (the firmware and the plant's model,
    # no ROS, no noise, 100 Hz; chosen on the wall clock, kept after the same grid in
    # lockstep, docs/flight_stacks.md "How the gains were found"); not tuned toward any
    # table of the paper.
    betaflight.angle_limit: 60.0          # deg: full-stick tilt; 0.1 rad is 9.5 % of the stick
    betaflight.angle_p_gain: 10.0         # ANGLE strength (Betaflight's default 50 overshot
                                          # 60 % on the OS4, whose torque is limited to 0.15 N m)
    betaflight.pid_roll: [30.0, 53.0, 30.0, 0.0]    # P I D F: I in Betaflight's ratio to P;
    betaflight.pid_pitch: [30.0, 53.0, 30.0, 0.0]   # F 0, since a step reference makes stick
    betaflight.pid_yaw: [45.0, 80.0, 0.0, 0.0]      # feedforward an impulse
    betaflight.rate_max: 670.0            # deg/s, linear
    betaflight.yaw_rate_max: 200.0        # deg/s, linear
    betaflight.yaw_gain: 1.5              # 1/s, the bridge's heading loop
    betaflight.altitude_gains: [3.0, 0.2, 3.5]  # the bridge's altitude loop
    # --clock wallclock only (in lockstep the one answer to each state is the command):
    # the firmware's newest output 6 ms after each state is the command: its PID loop
    # has run ~50 times on the sample by then, past the D term's peak at the first loop
    # (which, held for the 10 ms step, doubled the overshoot); the command still
    # reaches the plant before its next step.
    betaflight.answer_delay: 0.006

