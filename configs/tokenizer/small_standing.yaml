# The standing intake (issue: a user's own rig, out of the box): every rig's reference pose is
# derived from its motion (skeleton/canonical.h DeriveStandingPose), as a user's rig without a
# profile gets it; profiles give only the motion root, the unit and the up axis. Training rigs
# share one standing pose per manifest skeleton (pooled over its training clips); the 32
# reference-pose variants of each rig take the standing pose of one whole clip on a shape
# variant, as a user's single file does. 60% of the sub-batches are encoded and decoded on one
# of them (reference_share: a user's file meets its own reference, never the pooled one); of
# the rest, 30% retarget between the rig and one of its 8 shape or 32 reference variants.
# Continuing a model trained on profiles moves it to the new references:
#   anyrig train tokenizer --config THIS --init-from models/tokenizer.h5 ...
# (the model and bottleneck sections then come from that model; data.reference from here).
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
  reference: standing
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
  reference_variants: 32
  reference_share: 0.6
  retarget_share: 0.3
  weight_average: 0.998
