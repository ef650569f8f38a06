# small: the shipped default generator, sized for training on 2 CPU cores.
# MoMask's shape at a quarter of its width: masked transformer and residual transformer of
# 4 blocks each, width 256, on the 6 x 512 tokens of configs/tokenizer/small.yaml.
name: small
model:
  width: 256
  heads: 4
  layers: 4
  residual_layers: 4
  ff_mult: 2
  dropout: 0.1
  rig_width: 128
  max_tokens: 320
train:
  batch: 64
  steps: 4000
  lr: 0.0004
  warmup_steps: 200
  decay_per_1000: 0.7
  cond_drop: 0.1
  crop_tokens: 64
  creature_share: 0.5
  loop_seconds: 4
  validate_every: 250
  checkpoint_minutes: 5
sample:
  steps: 10
  cfg: 4
  temperature: 1
  top_k: 0.9
