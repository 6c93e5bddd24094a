# The original TIA Atari size: the task model as DreamerV2's; the distractor model's convolutions
# have depth 16 but its RSSM is as large as the task one; 30,906,908 world-model parameters in all.
cnn_depth: 48
deter: 600
stoch: 32
units: 400
distractor_cnn_depth: 16
distractor_deter: 600
distractor_stoch: 32
width: 1.0
