# Model mismatch: the plant's mass swept by ±20 % while every controller keeps its own
# model of the vehicle at the nominal 0.65 kg (/**:mass in common.yaml). A sweep of a
# quad_plant: parameter changes the plant only, so this is a robustness study of the
# laws against a wrong model (docs/campaigns.md, "Sweeps").
controllers: [pid, lyapunov, backstepping]
noises: [white]
scales: [1.0]
injections: [actuator]
seeds: 3
duration: 10.0
band: 2.0
sweep:
  quad_plant:mass: [0.52, 0.65, 0.78]
