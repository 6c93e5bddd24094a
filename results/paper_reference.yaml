# The paper's own numbers: Fu, Yang, Agrawal, Jaakkola, "Learning Task Informed Abstractions",
# ICML 2021 (arXiv 2106.15612). Each entry says where in the paper it stands.
# These are shown BESIDE this project's numbers in the rendered tables, never instead of them;
# no other file of the project carries a paper number. The one entry that is not the paper's own:
# fig7.baselines, the published scores of other methods that the paper's Fig. 7 draws beside its
# bars, each naming its source.

table4:
  source: "Appendix, Table 4 (tab:transfer_many): ManyWorld transfer to three distraction blocks; mean +/- std over seeds"
  cells:
    - {method: dreamer, distractors: 0, eval: in_domain, mean: 246.0, std: 3.5}
    - {method: dreamer, distractors: 1, eval: in_domain, mean: 242.9, std: 5.4}
    - {method: dreamer, distractors: 2, eval: in_domain, mean: 217.4, std: 29.3}
    - {method: tia, distractors: 1, eval: in_domain, mean: 246.1, std: 1.7}
    - {method: tia, distractors: 2, eval: in_domain, mean: 245.8, std: 1.8}
    - {method: dreamer, distractors: 0, eval: transfer, mean: 192.6, std: 18.9}
    - {method: dreamer, distractors: 1, eval: transfer, mean: 198.4, std: 27.4}
    - {method: dreamer, distractors: 2, eval: transfer, mean: 192.0, std: 35.1}
    - {method: tia, distractors: 1, eval: transfer, mean: 185.7, std: 21.4}
    - {method: tia, distractors: 2, eval: transfer, mean: 233.4, std: 6.5}

table3:
  source: "Appendix, Table 3 (tab:transfer_dmc): DMC transfer to 'walking the dog' videos; mean +/- std over seeds"
  cells:
    - {task: hopper_stand, method: dreamer, background: none, eval: in_domain, mean: 906.8, std: 29.3}
    - {task: hopper_stand, method: dreamer, background: video, eval: in_domain, mean: 183.8, std: 162.1}
    - {task: hopper_stand, method: tia, background: video, eval: in_domain, mean: 596.4, std: 234.1}
    - {task: hopper_stand, method: dreamer, background: noise, eval: in_domain, mean: 769.7, std: 205.4}
    - {task: hopper_stand, method: tia, background: noise, eval: in_domain, mean: 744.8, std: 75.8}
    - {task: hopper_stand, method: dreamer, background: none, eval: transfer, mean: 18.1, std: 12.1}
    - {task: hopper_stand, method: dreamer, background: video, eval: transfer, mean: 186.2, std: 142.2}
    - {task: hopper_stand, method: tia, background: video, eval: transfer, mean: 629.4, std: 231.5}
    - {task: hopper_stand, method: dreamer, background: noise, eval: transfer, mean: 357.4, std: 206.7}
    - {task: hopper_stand, method: tia, background: noise, eval: transfer, mean: 354.9, std: 136.9}
    - {task: walker_run, method: dreamer, background: none, eval: in_domain, mean: 728.2, std: 37.8}
    - {task: walker_run, method: dreamer, background: video, eval: in_domain, mean: 520.2, std: 84.4}
    - {task: walker_run, method: tia, background: video, eval: in_domain, mean: 625.3, std: 64.7}
    - {task: walker_run, method: dreamer, background: noise, eval: in_domain, mean: 737.6, std: 26.7}
    - {task: walker_run, method: tia, background: noise, eval: in_domain, mean: 696.9, std: 43.9}
    - {task: walker_run, method: dreamer, background: none, eval: transfer, mean: 127.4, std: 34.0}
    - {task: walker_run, method: dreamer, background: video, eval: transfer, mean: 530.9, std: 76.9}
    - {task: walker_run, method: tia, background: video, eval: transfer, mean: 645.3, std: 78.4}
    - {task: walker_run, method: dreamer, background: noise, eval: transfer, mean: 341.1, std: 108.9}
    - {task: walker_run, method: tia, background: noise, eval: transfer, mean: 345.5, std: 138.0}
    - {task: cheetah_run, method: dreamer, background: none, eval: in_domain, mean: 876.3, std: 36.0}
    - {task: cheetah_run, method: dreamer, background: video, eval: in_domain, mean: 325.7, std: 96.6}
    - {task: cheetah_run, method: tia, background: video, eval: in_domain, mean: 556.6, std: 167.7}
    - {task: cheetah_run, method: dreamer, background: noise, eval: in_domain, mean: 754.9, std: 67.0}
    - {task: cheetah_run, method: tia, background: noise, eval: in_domain, mean: 734.2, std: 163.4}
    - {task: cheetah_run, method: dreamer, background: none, eval: transfer, mean: 21.1, std: 7.7}
    - {task: cheetah_run, method: dreamer, background: video, eval: transfer, mean: 312.6, std: 115.7}
    - {task: cheetah_run, method: tia, background: video, eval: transfer, mean: 557.4, std: 194.6}
    - {task: cheetah_run, method: dreamer, background: noise, eval: transfer, mean: 227.0, std: 75.1}
    - {task: cheetah_run, method: tia, background: noise, eval: transfer, mean: 309.5, std: 233.2}

text_ttest:
  source: "Appendix, 'The learning curves for the DMC domains...': two-tailed test, TIA vs Dreamer at 1M steps (video backgrounds)"
  cells:
    - {task: hopper_stand, t: 3.17, p: 0.014}
    - {task: walker_run, t: 2.28, p: 0.052}
    - {task: cheetah_run, t: 2.21, p: 0.061}

text_pixel_share:
  source: "Appendix, Performance Gap section: ratio of pixels replaced by the background video"
  cells:
    - {domain: walker, percent: 63}
    - {domain: hopper, percent: 77}
    - {domain: cheetah, percent: 83}

# What each of the paper's figures shows, in one line (the report prints it beside ours; the
# figures' own data are not published).
fig1:
  source: "Fig. 1 (fig:model_capacity): Dreamer on Cheetah Run at 0.5x, 1x, 2x model size"
  shows: "Without distraction the return barely changes with model size; with natural video it is much lower and grows monotonically with size."
fig4:
  source: "Fig. 4 (fig:rendering_robotank): Atari Robotank"
  shows: "TIA's task model keeps the crosshair and the radar and drops the textures of the raw frame."
fig5:
  source: "Fig. 5 (fig:rendering): ManyWorld, Cheetah Run, Hopper Stand"
  shows: "Dreamer mistakes the ManyWorld distractor for the target and spends its capacity on the video; TIA's task model isolates the target and goal (the agent's body on DMC), its distractor model the rest."
fig6:
  source: "Fig. 6 (fig:learning_manydmc): learning curves, mean and std over five seeds"
  shows: "TIA learns faster and ends higher than Dreamer and Dreamer-Inverse on ManyWorld with 1 and 2 distractors and on Cheetah Run, Walker Run and Hopper Stand with natural video."
fig7:
  source: "Fig. 7 (fig:atari): Atari at 100M steps"
  shows: "TIA improves on DreamerV2 in Demon Attack, Robotank and Yars Revenge."
  # The figure also draws DreamerV2 at 200M frames, DQN and Rainbow at 200M; its text gives none of
  # their numbers. DQN and Rainbow below are the sticky-action scores of the baselines file of the
  # DreamerV2 code the paper builds on (probably what the figure draws, not checked against it).
  # DreamerV2 at 200M frames is left out: that repository publishes its learning curves
  # (scores/atari-dreamerv2.json), and which point of them the figure shows is not stated.
  baselines:
    - label: "DQN, 200M frames"
      source: "danijar/dreamerv2 scores/baselines.json (commit 650e92d854e38f34aa57475eb1364c5926a18665), key dqn_sticky_2e8"
      scores: {demon_attack: 6361.58, robotank: 59.77, yars_revenge: 23909.38}
    - label: "Rainbow, 200M frames"
      source: "danijar/dreamerv2 scores/baselines.json (commit 650e92d854e38f34aa57475eb1364c5926a18665), key rainbow_sticky_2e8"
      scores: {demon_attack: 17071.26, robotank: 65.52, yars_revenge: 45542.03}
fig8:
  source: "Fig. 8 (fig:reward_dissociation): reward NLL during learning"
  shows: "The distractor model's reward NLL follows the mean predictor's, while the task model's stays just above the 0.92 lower bound."
fig9a:
  source: "Fig. 9a (fig:16_videos): Cheetah Run with 16 videos"
  shows: "With 16 videos the curves vary much less, and TIA significantly outperforms Dreamer."
fig9b:
  source: "Fig. 9b (fig:box_plot): returns at 1M steps over five seeds for 16, 64 and 737 videos"
  shows: "TIA returns more than Dreamer at every number of videos; the spread grows with the number of videos."
fig9c:
  source: "Fig. 9c (fig:motivation_follow_up): model size at 1M steps"
  shows: "TIA outperforms Dreamer irrespective of the model size."
fig10:
  source: "Fig. 10 (fig:dmc_drop): Dreamer with and without video on ten DMC domains"
  shows: "Adding the video background costs Dreamer return and data efficiency on every domain."
fig11:
  source: "Fig. 11 (fig:dmc_all): TIA and Dreamer on ten DMC domains with video"
  shows: "TIA closes or narrows the gap on Walker Run, Hopper Hop, Reacher Easy, Hopper Stand and Cheetah Run; the walker stand/walk gaps are small to begin with; Cartpole Swingup and Cup Catch stay hard for both."
fig12:
  source: "Fig. 12 (fig:failure_rendering): a successful walker agent and the two failure types"
  shows: "Success: each model reconstructs its part. Type 1: the distractor model takes over the whole reconstruction (random policy). Type 2: the task model tries to capture everything and the policy stays below 400."
