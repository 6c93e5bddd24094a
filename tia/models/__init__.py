"""Networks, the RSSM and the distributions of the learner."""

import math

#: 0.5 log(2 pi): the normaliser of a unit-variance Normal, so the least NLL a unit-variance head can
#: reach (the floor of the reward-dissociation figure, Fig. 8).
HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)
