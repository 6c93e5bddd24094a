# ManyWorld size (ours): two equal models of about 0.48M parameters each (0.96M world model in all),
# against Dreamer's 1.01M.
cnn_depth: 16
deter: 120
stoch: 18
units: 200
distractor_cnn_depth: 16
distractor_deter: 120
distractor_stoch: 18
width: 1.0
