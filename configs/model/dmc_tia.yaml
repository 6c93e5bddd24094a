# The original tia.yaml DMC size: task and distractor models 200/30/26 each, 10.09M parameters in all
# (reference section 7).
cnn_depth: 26
deter: 200
stoch: 30
units: 400
distractor_cnn_depth: 26
distractor_deter: 200
distractor_stoch: 30
width: 1.0
