# Two choices the paper leaves open, on the default plant and seed: the constant k of eq. (14)'s robust
# term (k_vsc; "a few mN·m", not given) and the velocity estimator that feeds q-dot to every controller
# (the paper does not say how q-dot was obtained from the encoders); savgol and butterworth are
# model-free, the observer (the default since) is compared in table4-observer.yaml.
#   rig sweep configs/campaigns/table4-choices.yaml
name: table4-choices
base: ../uarm.yaml
controllers: [nom, nn1, nn2, fs1, fs2]
vary:
  control.k_vsc: [0.001, 0.003, 0.01]
  estimation.method: [savgol, butterworth]
