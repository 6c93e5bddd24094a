description: "Every Atari output of the paper: Fig. 7 (atari) and Fig. 4 (atari_rendering)."
include: [atari, atari_rendering]
