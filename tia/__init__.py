"""TIA learner: Dreamer, TIA and Dreamer-Inverse world models, envs, training and evaluation.

Public API (all the pipeline may use): ``tia.train.train``, ``tia.evaluate.evaluate`` and
``tia.evaluate.evaluate_policy``, ``tia.config`` (``compose``, ``from_dict``, ``identity``),
``tia.rundir`` (the run directory contract) and :data:`LEARNER_VERSION`.
"""

#: Bump when a change alters the numbers a run produces; the pipeline keys cached runs on it.
#: ``tests/test_learner_version.py`` fails when the numbers move while it stays.
LEARNER_VERSION = "1"
