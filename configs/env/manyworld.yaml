# ManyWorld (ours; see tia/envs/manyworld.py). 250-step episodes, reward in (0, 1] per step.
name: manyworld
distractors: 0
image_size: 32
time_limit: 250
action_repeat: 1
goal_range: 0.2
