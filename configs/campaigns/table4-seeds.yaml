# Table 4 over seeds: the five controllers on the default plant (configs/uarm.yaml), 20 seeds of the
# simulated rig's noise (sensor noise and cell offsets). Every controller runs every seed.
#   rig sweep configs/campaigns/table4-seeds.yaml
name: table4-seeds
base: ../uarm.yaml
controllers: [nom, nn1, nn2, fs1, fs2]
vary:
  estimation.method: [savgol]   # the default when the README's figures were made (now: observer)
  seed: {range: [0, 20]}
