# Dreamer-Inverse: inverse-dynamics head instead of the image decoder.
# inverse_target: original (the original code's off-by-one target) | corrected
name: inverse
inverse_target: original
