description: >-
  Why Dreamer and TIA lose on ManyWorld's transfer env: manyworld_cpu's runs with 2 distractors
  (seeds 0-2) evaluated in-domain, on the transfer env (a third block, purple, a colour no run saw
  in training), with a third block of a training colour instead, and with the two training blocks'
  green swapped for purple. 0.8 minutes on a 2-core AMD EPYC with AVX-512 after manyworld_cpu (its
  runs, 12 more evaluations); on its own it trains those 6 runs first.
outputs: [table4]
# manyworld_cpu's settings, so that its runs with 2 distractors are these runs (the same keys).
extends: manyworld_cpu
seeds: [0, 1, 2]
cells:
  - {method: dreamer, env.distractors: 2}
  - {method: tia, env.distractors: 2, model: manyworld_tia_dreamer_size}
evaluations:
  - {name: in_domain, episodes: 10}
  - {name: transfer, episodes: 10, env: {distractors: 3}}
  - {name: third_block_seen_colour, episodes: 10, env: {distractors: 3, distractor_colours: [yellow, green, green]}}
  - {name: unseen_colour_in_place, episodes: 10, env: {distractor_colours: [yellow, purple]}}
references: [random, servo]
