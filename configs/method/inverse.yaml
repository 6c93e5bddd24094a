# Dreamer-Inverse: inverse-dynamics head instead of the image decoder.
# inverse_target: original (the original code's off-by-one target, an input of s_t) | corrected
# (the action between s_t and s_t+1, an input of s_t+1: either can be read off the features)
name: inverse
inverse_target: original
