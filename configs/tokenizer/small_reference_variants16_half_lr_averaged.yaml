# small_reference_variants16_half_lr.yaml with an exponential average of the weights
# (train.weight_average 0.998), which the run's model file gets. The 2026-12-16 release shipped the mean of
# the last 6 checkpoints of a run of the half-lr config (about 940 steps); this decay gives an
# average of about the same mean age, inside the loop (results/weight_average.md). For the next
# continuation:
#   anyrig launch --nproc 2 -- anyrig train tokenizer --config THIS --init-from models/tokenizer.h5 ...
name: small
model:
  width: 64
  heads: 4
  ff_mult: 2
  encoder_blocks: 3
  decoder_blocks: 3
bottleneck:
  kind: rvq
  latent_dim: 256
  downsample: 4
  layers: 6
  codebook_size: 512
data:
  fps: 20
  window: 64
  overlap: 16
train:
  batch: 16
  rigs_per_step: 4
  steps: 20000
  lr: 0.000075
  warmup_steps: 20
  decay_per_1000: 0.9
  validate_every: 250
  checkpoint_minutes: 5
  rig_variants: 8
  reference_variants: 16
  retarget_share: 0.3
  weight_average: 0.998
