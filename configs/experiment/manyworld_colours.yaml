description: >-
  Why Dreamer and TIA lose on ManyWorld's transfer env: manyworld_cpu's runs with 2 distractors
  (seeds 0-2) evaluated in-domain, on the transfer env (a third block, purple, a colour no run saw
  in training), with a third block of a training colour instead, and with the two training blocks'
  green swapped for purple. 55 s on a 2-core AMD EPYC after manyworld_cpu (its runs, 12 more
  evaluations); on its own it trains those 6 runs first.
outputs: [table4]
budget: mini
seeds: [0, 1, 2]
# manyworld_cpu's settings, so that its runs with 2 distractors are these runs (the same keys).
overrides:
  - model.width=0.5
  - agent.free_nats=0.1
  - agent.model_lr=1.0e-3
  - agent.action_init_std=1.0
  - agent.imagine_starts=64
budgets:
  smoke: {seeds: [0], episodes: 2}
  mini:
    overrides:
      - budget.steps=27500
      - budget.eval_episodes=10
cells:
  - {method: dreamer, env.distractors: 2}
  - {method: tia, env.distractors: 2}
evaluations:
  - {name: in_domain, episodes: 10}
  - {name: transfer, episodes: 10, env: {distractors: 3}}
  - {name: third_block_seen_colour, episodes: 10, env: {distractors: 3, distractor_colours: [yellow, green, green]}}
  - {name: unseen_colour_in_place, episodes: 10, env: {distractor_colours: [yellow, purple]}}
references: [random, servo]
