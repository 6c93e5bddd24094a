# ManyWorld size (ours; the paper only says "1 million parameters" for ManyWorld):
# Dreamer world model 1.01M parameters, matched by TIA's two models together (0.96M).
cnn_depth: 28
deter: 170
stoch: 26
units: 200
width: 1.0
