description: >-
  Every DeepMind Control output of the paper: Table 3, Figs. 1, 5, 6, 8, 9a-c, 10, 11 and 12, and
  the t-tests. Each output is defined in the experiment that lists it; runs two of them share train
  once. GPU work at the paper budget (267 runs of 1M env steps); budget=cpu is its CPU miniature
  (108 runs of 20,000 env steps, seeds 0 and 1, a quarter of every width: about a day of a 2-core
  CPU, the structure only); budget=smoke checks the whole structure in about an hour.
include: [dmc_transfer, dmc_all_domains, dmc_curves, model_capacity, video_count, dmc_failures]
