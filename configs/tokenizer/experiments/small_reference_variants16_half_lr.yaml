# small_reference_variants16.yaml at half its learning rate (7.5e-5): continuing the shipped
# tokenizer, 934 steps of this beat the shipped model on Bandai (JR 0.1022, JPL 2.89 cm),
# zero-shot, CMU and retargeting, where 3,823 steps at 1.5e-4 lost Bandai accuracy
# (results/reference_variants.md). The recipe for the next continuation:
#   anyrig launch --nproc 2 -- anyrig train tokenizer --config THIS --init-from models/tokenizer.h5 ...
# 16 reference-pose variants (a shape variant in the canonical form an unprofiled rig gets,
# referenced to a training frame) and 8 shape variants per rig; 30% of the sub-batches retargeted.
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
