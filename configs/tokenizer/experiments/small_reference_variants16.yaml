# small_reference_variants.yaml with 16 reference-pose variants of every training rig in
# place of 8, so the decoder meets more reference poses (the benchmark gives each test clip
# its own frame 0 as the reference). Reference-pose variants: a shape variant in the canonical
# form an unprofiled user rig gets, referenced to a training frame of the rig (frame 0 of a
# clip or any frame). 8 shape variants (bone lengths; joints inserted, names converted); 30% of
# the sub-batches are encoded on one rig and decoded on a variant of it, or the other way round.
# For `train tokenizer --init-from models/tokenizer.h5`: the model, bottleneck and data
# sections then come from that model.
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
  reference_variants: 16
  retarget_share: 0.3
