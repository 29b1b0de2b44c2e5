# A small campaign (2 x 2 x 2 x 3 seeds, 6 s runs): a quick look, and the tests' case.
# 5 s after the steps is enough for backstepping to settle on every axis, altitude too
# (2.6 s without noise, docs/controllers.md); PID's altitude loop, as printed, does not.
controllers: [pid, backstepping]
noises: [white, brown]
scales: [0.5, 2.0]
injections: [actuator]
seeds: 3
duration: 6.0
band: 5.0
params: ["quad_plant:reference_times=[0.0,1.0]"]
