description: "The whole paper: every DeepMind Control, ManyWorld and Atari output."
include: [paper_dmc, paper_manyworld, paper_atari]
