description: >-
  Every DeepMind Control output of the paper: Table 3, Figs. 1, 5, 6, 8, 9a-c, 10, 11 and 12, and
  the t-tests. Each output is defined in the experiment that lists it; runs two of them share train
  once.
include: [dmc_transfer, dmc_all_domains, dmc_curves, model_capacity, video_count, dmc_failures]
