# The original dreamer.yaml / inverse.yaml DMC size: Dreamer world model 10.27M parameters, as many as
# TIA's two models together (reference section 7).
cnn_depth: 45
deter: 283
stoch: 42
units: 400
width: 1.0
