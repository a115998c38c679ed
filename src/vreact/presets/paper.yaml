# The paper's sizes (300 x 300 frames, MobileNetV2): for a GPU.
name: paper
backbone: mobilenet_v2
env:
  image_size: 300
  camera_mode: agent
