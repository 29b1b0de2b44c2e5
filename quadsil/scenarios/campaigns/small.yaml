# A small campaign (2 x 2 x 2 x 3 seeds, short runs): a quick look, and the tests' case.
controllers: [pid, backstepping]
noises: [white, brown]
scales: [0.5, 2.0]
injections: [actuator]
seeds: 3
duration: 2.5
band: 5.0
params: ["quad_plant:reference_times=[0.0,0.5]"]
