# base: the paper's size: 8.23M parameters against its 8.41M (`anyrig model info` prints it;
# width 232 = 8 heads of 29). Too slow to train on 2 CPU cores in a few hours; here for
# machines with more compute.
name: base
model:
  width: 232
  heads: 8
  ff_mult: 2
  encoder_blocks: 3
  decoder_blocks: 3
bottleneck:
  kind: rvq
  latent_dim: 256
  downsample: 4
  layers: 6
  codebook_size: 512
train:
  batch: 32
  rigs_per_step: 4
  steps: 100000
  lr: 0.0002
