# Dreamer (V1): image reconstruction + reward + KL.
name: dreamer
