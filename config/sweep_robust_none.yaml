# Issue 30's paired sweep (docs/sweep.md): `./run.sh sweep run config/sweep_robust_none.yaml`.
# The adaptive law WITHOUT the robust modification (the paper's law) on the worlds
# tight_loop (0.4 m bends, closed) and scurve (0.6 m and 1.5 m arcs, open at both ends: the
# robot stops at the tape's end), regulated speed on;
# config/sweep_robust.yaml is the same sweep, same seeds, with the
# sigma-modification: the two folders pair run by run on the seed (same world, same
# parameter errors, same speed). The world's robot gives the start (no start factors).
name: robust_worlds_none
runs: 300
seed: 0
duration: 40.0             # tight loop at 1 m/s requested: >= 3 laps regulated
fidelity: core
laws: [adaptive]
paired: true
params_file: track.yaml    # the worlds' own params_file: curve features, curvature feed-forward
factors:
  world: {choice: [worlds/tight_loop.yaml, worlds/scurve.yaml]}
  mass_ratio: {loguniform: [0.3, 3.0]}
  inertia_ratio: {loguniform: [0.3, 3.0]}
  gamma_ratio: {loguniform: [0.3, 3.0]}
  v_d: {uniform: [0.5, 1.0]}                     # [m/s] requested
  controller.adaptation_modification: {value: none}
  controller.adaptation_sigma: {value: 0.3}
  controller.regulate_curvature: {value: true}
  controller.regulate_tape_end: {value: true}
  controller.regulate_confidence: {value: true}
