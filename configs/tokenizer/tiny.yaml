# tiny: for unit tests (seconds per step on one core). Same network, small sizes.
name: tiny
model:
  width: 16
  heads: 2
  ff_mult: 2
  encoder_blocks: 1
  decoder_blocks: 1
  max_frames: 64
bottleneck:
  kind: rvq
  latent_dim: 16
  downsample: 4
  layers: 6
  codebook_size: 32
data:
  fps: 20
  window: 16
  overlap: 4
  min_frames: 8
train:
  batch: 4
  rigs_per_step: 2
  steps: 10
  lr: 0.002
  warmup_steps: 2
  validate_every: 5
  log_every: 1
