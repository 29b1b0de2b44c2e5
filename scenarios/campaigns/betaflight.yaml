# The real firmware beside the paper's three laws: 4 controllers x 5 colors x 10 seeds
# = 200 runs of 20 s. Betaflight flies in lockstep (its lockstep build, python -m quadsil
# install-betaflight-lockstep), so each of its runs is reproducible per seed like the
# laws' and its cells get confidence intervals. With --jobs 2 two firmwares fly at once,
# each in a network namespace of its own.
controllers: [pid, lyapunov, backstepping, betaflight]
noises: [white, pink, brown, blue, purple]
scales: [1.0]
injections: [actuator]
seeds: 10
duration: 20.0
band: 2.0
params: []
