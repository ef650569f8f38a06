# The standing intake (issue: a user's own rig, out of the box): every rig's reference pose is
# derived from its motion (skeleton/canonical.h DeriveStandingPose), as a user's rig without a
# profile gets it; profiles give only the motion root, the unit and the up axis. Training rigs
# share one standing pose per manifest skeleton (pooled over its training clips); the 16
# reference-pose variants of each rig take the standing pose of one whole clip on a shape
# variant, as a user's single file does. 8 shape variants; 30% of the sub-batches retarget.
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
  reference_variants: 16
  retarget_share: 0.3
  weight_average: 0.998
