# Table 4 over seeds with the model observer for q-dot (the default estimator of configs/uarm.yaml), to set
# beside table4-seeds.yaml (Savitzky-Golay): the estimator is a choice the paper leaves open.
#   rig sweep configs/campaigns/table4-observer.yaml
name: table4-observer
base: ../uarm.yaml
controllers: [nom, nn1, nn2, fs1, fs2]
vary:
  estimation.method: [observer]
  seed: {range: [0, 5]}
