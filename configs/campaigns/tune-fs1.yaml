# FS1's gains tuned by NSGA-II (the genetic search of Section 8's future work) for tracking error and
# control effort, each trial scored by the mean over 4 plants of the table4-plants family (same plants for
# every trial). The first trial is Table 3's gains, scored the same way.
#   rig tune configs/campaigns/tune-fs1.yaml
name: tune-fs1
base: ../uarm.yaml
controller: fs1
trials: 24
sampler: nsga2
population: 8
seed: 0
objective: [L2_rad, E_tau_Nms]
statistic: mean
plants:
  vary:
    plant.mass_factors[*]: {uniform: [0.9, 1.3]}
    plant.inertia_factors[*]: {uniform: [0.9, 1.4]}
    plant.viscous_friction[*]: {uniform: [0.002, 0.03]}
    plant.coulomb_friction[*]: {uniform: [0.0, 0.012]}
    plant.torque_constant_error[*]: {uniform: [-0.08, 0.08]}
    seed: {integers: [0, 9999]}
  lhs: {samples: 4, seed: 11}
space:
  control.p: {loguniform: [0.5, 10.0]}
  control.k0: {loguniform: [0.05, 2.0]}
  control.k_lambda[*]: {loguniform: [0.5, 8.0]}
  control.rho[*]: {loguniform: [0.1, 5.0]}
  control.k_vsc: {loguniform: [0.0005, 0.02]}
  control.fuzzy.position_universe_deg: {loguniform: [0.002, 0.05]}
  control.fuzzy.velocity_universe_deg_s: {loguniform: [0.05, 1.0]}
