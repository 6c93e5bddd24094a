description: >-
  The ManyWorld panel of the paper's Fig. 12 (understanding failure cases) at manyworld_cpu's
  settings: TIA with 2 distractors and Table 2's lambdas (success; the run manyworld_cpu trains for
  seed 0), with lambda_Os ten times larger (the distractor model takes over the reconstruction,
  failure type 1) and with lambda_Radv a hundred times smaller (the distractor model is free to take
  the reward-relevant features). Two runs of its own, 12.8 minutes on a 2-core AMD EPYC
  with AVX-512 (two at a time, with TIA's models at Dreamer's size as in manyworld_cpu).
outputs: [fig12]
# manyworld_cpu's settings, so that its first condition is manyworld_cpu's TIA run of seed 0.
extends: manyworld_cpu
seeds: [0]
cells:
  - {method: tia, env.distractors: 2, model: manyworld_tia_dreamer_size}
conditions:
  - {}                         # Table 2: lambda_Radv 150, lambda_Os 2.0
  - {method.lambda_os: 20.0}
  - {method.lambda_radv: 1.5}
evaluations:
  - {name: in_domain, episodes: 10}
