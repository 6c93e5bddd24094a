description: >-
  The paper's Figs. 9a and 9b: Cheetah Run with 16, 64 and 737 background videos (TIA and Dreamer).
  Needs a folder of at least 737 videos: env.video_source=<Kinetics driving_car folder> on the
  command line (the embedded offline set holds 8).
outputs: [fig9a, fig9b]
budget: paper
seeds: [0, 1, 2, 3, 4]
grid:
  env: [dmc]
  env.task: [cheetah_run]
  env.background: [video]
  env.video_mode: [episode]
  method: [dreamer, tia]
  env.num_videos: [16, 64, 737]
evaluations:
  - {name: in_domain, episodes: 10}
