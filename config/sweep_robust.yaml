# Issue 30's paired sweep (docs/sweep.md): `./run.sh sweep run config/sweep_robust.yaml`.
# The adaptive law WITH the robust modification (sigma) on the tight loop (0.4 m bends),
# regulated speed on; config/sweep_robust_none.yaml is the same sweep, same seeds, with the
# paper's law (no modification): the two folders pair run by run on the seed. For the
# S-curve set params_file to worlds/scurve.yaml in both (and name: robust_scurve[_none]).
name: robust_tight_loop
runs: 300
seed: 0
duration: 40.0             # 1 m/s requested: >= 3 laps regulated
fidelity: core
laws: [adaptive]
paired: true
params_file: track.yaml          # until config/worlds/tight_loop.yaml exists (W1): then worlds/tight_loop.yaml
factors:
  mass_ratio: {loguniform: [0.3, 3.0]}
  inertia_ratio: {loguniform: [0.3, 3.0]}
  gamma_ratio: {loguniform: [0.3, 3.0]}
  v_d: {uniform: [0.5, 1.0]}                     # [m/s] requested
  start_side: {choice: [left, right]}
  start_distance: {uniform: [0.0, 0.1]}          # [m] from the tape
  start_heading: {uniform: [-0.2, 0.2]}          # [rad] from the tape's direction
  controller.adaptation_modification: {value: sigma}
  controller.adaptation_sigma: {value: 0.3}
  controller.regulate_curvature: {value: true}
  controller.regulate_tape_end: {value: true}
  controller.regulate_confidence: {value: true}
