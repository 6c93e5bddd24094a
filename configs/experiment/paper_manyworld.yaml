description: >-
  Every ManyWorld output of the paper: Table 4, Fig. 6 (ManyWorld panels, with Dreamer-Inverse),
  Figs. 8 and 5.
include: [manyworld, manyworld_curves]
