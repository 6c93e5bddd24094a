# ManyWorld (ours; see tia/envs/manyworld.py): 250 env steps per episode, reward in (0, 1] per env
# step, the agent decides every 2 env steps. The goal sits at the centre; goal_range > 0 draws it
# per episode in [-goal_range, goal_range]^2 m (a harder variant: goal_range=0.2). The distractor
# blocks take the colours of distractor_colours in order (yellow, green, purple, black).
name: manyworld
distractors: 0
image_size: 32
time_limit: 250
action_repeat: 2
goal_range: 0.0
distractor_colours: [yellow, green, purple]
