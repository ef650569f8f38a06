# tiny: for tests only (seconds per step on one core).
name: tiny
model:
  width: 32
  heads: 2
  layers: 1
  residual_layers: 1
  ff_mult: 2
  dropout: 0.0
  rig_width: 16
  max_tokens: 320
train:
  batch: 8
  steps: 20
  lr: 0.002
  warmup_steps: 2
  crop_tokens: 16
  log_every: 5
  validate_every: 10
sample:
  steps: 4
