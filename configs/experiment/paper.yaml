description: "The whole paper: every DeepMind Control and ManyWorld output (Atari is not built yet)."
include: [paper_dmc, paper_manyworld]
