# The original DreamerV2 Atari size: depth-48 ELU convolutions, 600 GRU units, 32 categorical latents
# (of method.classes = 32 classes), 400-unit heads; 19,975,379 world-model parameters at 18 actions.
cnn_depth: 48
deter: 600
stoch: 32
units: 400
width: 1.0
