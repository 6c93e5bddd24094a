# The paper's Table 2: lambda_Radv / lambda_Os of TIA per domain. The pipeline gives a TIA cell the
# values of the first entry whose selectors (every key but the values and the label) all match the
# cell; `python -m pipeline figures` renders Table 2 from this file.
- {label: "ManyWorld, 1 Distractor", env: manyworld, env.distractors: 1, lambda_radv: 600.0, lambda_os: 2.0}
- {label: "ManyWorld, 2 Distractor", env: manyworld, env.distractors: 2, lambda_radv: 150.0, lambda_os: 2.0}
- {label: "Cartpole Swingup", env: dmc, env.task: cartpole_swingup, lambda_radv: 30000.0, lambda_os: 2.0}
- {label: "Hopper Stand", env: dmc, env.task: hopper_stand, lambda_radv: 30000.0, lambda_os: 2.0}
- {label: "Hopper Hop", env: dmc, env.task: hopper_hop, lambda_radv: 30000.0, lambda_os: 2.0}
- {label: "Cheetah Run", env: dmc, env.task: cheetah_run, lambda_radv: 20000.0, lambda_os: 1.5}
- {label: "Walker Run", env: dmc, env.task: walker_run, lambda_radv: 20000.0, lambda_os: 0.25}
- {label: "Walker Walk", env: dmc, env.task: walker_walk, lambda_radv: 20000.0, lambda_os: 0.25}
- {label: "Walker Stand", env: dmc, env.task: walker_stand, lambda_radv: 20000.0, lambda_os: 0.25}
- {label: "Finger Spin", env: dmc, env.task: finger_spin, lambda_radv: 30000.0, lambda_os: 2.5}
- {label: "Reacher Easy", env: dmc, env.task: reacher_easy, lambda_radv: 20000.0, lambda_os: 1.0}
