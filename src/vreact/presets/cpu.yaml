# Default preset: small images and a small CNN, sized for a laptop / 2-core CPU.
name: cpu
backbone: small_cnn
env:
  image_size: 64
  camera_mode: agent
