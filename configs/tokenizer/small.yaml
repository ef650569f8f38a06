# small: the shape of the Python peer (../shared/bench/peer_sata.py): width 64, 4 heads,
# FF x2, 3 + 3 blocks, latent 256, 6 x 512 codes, two stride-2 convolutions down and up.
# The default shipped tokenizer is trained with this config on 2 CPU cores.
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
  lr: 0.0005
  warmup_steps: 200
  decay_per_1000: 0.9
  validate_every: 250
  checkpoint_minutes: 5
