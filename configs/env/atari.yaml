# Atari 2600 through ale-py's bundled ROMs (tia/envs/atari.py), preprocessed as the original DreamerV2
# code: sticky actions 0.25, all 18 actions, up to 30 no-ops at reset, 4 frames per agent step
# (max-pooled), 64x64 grayscale, a lost life does not end the episode, 108,000 frames per episode.
# env.game takes any ale-py game id (python -c "from tia.envs.atari import games; print(games())").
name: atari
game: pong
image_size: 64
time_limit: 108000
action_repeat: 4
sticky_actions: 0.25
full_action_space: true
noop_max: 30
grayscale: true
life_done: false
