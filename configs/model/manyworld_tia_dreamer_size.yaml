# TIA on ManyWorld with each of its two models at Dreamer's ManyWorld size (configs/model/manyworld_dreamer.yaml),
# so its world model has 2.3 times Dreamer's parameters instead of the paper's matched total
# (manyworld_tia.yaml). The original code's Atari configuration sizes TIA the same way: the task
# model as large as the baseline's, the distractor RSSM as large as the task RSSM. On one CPU at
# model.width=0.5 the matched task model (depth 8, deter 60, stoch 9) took off about 5,000 env
# steps later than Dreamer; at this size TIA takes off with it (docs/manyworld_cpu.md).
cnn_depth: 28
deter: 170
stoch: 26
units: 200
distractor_cnn_depth: 28
distractor_deter: 170
distractor_stoch: 26
width: 1.0
