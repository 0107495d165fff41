# Table 4 over a family of plausible plants: 40 plants drawn by one Latin hypercube, each with its own
# noise seed; the five controllers run every plant. The family brackets the default plant (mass 1.10-1.15,
# inertia 1.15-1.20, viscous 0.005-0.010, Coulomb 0.002-0.004, torque constant within 5 %):
#   link masses 0.9-1.3 x nominal, inertias 0.9-1.4 x nominal (each link on its own),
#   viscous friction 0.002-0.03 N·m·s/rad, Coulomb friction 0-0.012 N·m (each joint on its own),
#   torque-constant error within ±8 % per joint.
#   rig sweep configs/campaigns/table4-plants.yaml
name: table4-plants
base: ../uarm.yaml
controllers: [nom, nn1, nn2, fs1, fs2]
vary:
  estimation.method: [savgol]   # the default when the README's figures were made (now: observer)
  plant.mass_factors[*]: {uniform: [0.9, 1.3]}
  plant.inertia_factors[*]: {uniform: [0.9, 1.4]}
  plant.viscous_friction[*]: {uniform: [0.002, 0.03]}
  plant.coulomb_friction[*]: {uniform: [0.0, 0.012]}
  plant.torque_constant_error[*]: {uniform: [-0.08, 0.08]}
  seed: {integers: [0, 9999]}
lhs: {samples: 40, seed: 2013}
