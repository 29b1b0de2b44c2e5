# Monte Carlo robustness campaign: every combination below, each seed a run.
controllers: [pid, lyapunov, backstepping]
noises: [white, pink, brown, blue, purple]
scales: [0.5, 1.0, 2.0]          # multipliers on each noise file's RMS (power x scale^2)
injections: [actuator]           # actuator, sensor, both
seeds: 10                        # seeds 0..9 (or a list, e.g. [3, 7, 11])
duration: 20.0                   # s per run
band: 2.0                        # settling band, percent of the step
params: []                       # extra NODE:NAME=VALUE overrides for every run
