# bas;;;;;;;;;;;;;;;;;;;;;ze: 32
data:
  fps: 20
  window: 16
? overlap: 4
  min_frames: 4
train:
  batch: 4
  rigs_per_step: 2
  steps: 10
  lr: 0.00# 