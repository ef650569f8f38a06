# small, continued with the retargeting augmentation at a quarter share (train/rig_variants.h): 8 variants of
# every training rig (bone lengths; joints inserted, names converted), a quarter of the sub-batches
# encoded on one rig and decoded on a variant of it. For `train tokenizer --init-from
# models/tokenizer.h5`: the model, bottleneck and data sections then come from that model;
# the learning rate starts where the shipped run's schedule had decayed to (5e-4 * 0.9^11.6).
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
  lr: 0.00015
  warmup_steps: 20
  decay_per_1000: 0.9
  validate_every: 250
  checkpoint_minutes: 5
  rig_variants: 8
  retarget_share: 0.25
