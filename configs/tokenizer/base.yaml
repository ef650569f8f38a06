# base: the paper's size (about 8.41M parameters, `anyrig model info` prints it). Too slow to
# train on 2 CPU cores in a session; here for machines with more compute.
name: base
model:
  width: 256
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
