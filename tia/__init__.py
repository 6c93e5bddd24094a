"""TIA learner: Dreamer, TIA and Dreamer-Inverse world models, envs, training and evaluation.

Public API (all the pipeline may use): ``tia.train.train``, ``tia.evaluate.evaluate`` and
``tia.evaluate.evaluate_policy``, ``tia.config`` (``compose``, ``from_dict``, ``identity``),
``tia.rundir`` (the run directory contract), :func:`learner_version` and :data:`REFERENCE_VERSION`.
"""

#: The version of the numbers each method's runs compute. The pipeline keys a stored run and its
#: evaluations on its method's entry, so that a change to one method retrains that method's runs and
#: keeps the others'. Bump a method's entry when a change alters its numbers (every entry when the
#: change is in code they share: envs, replay, collection); ``tests/test_learner_version.py`` fails
#: when a method's numbers move while its entry stays.
#: Version 2 of TIA, DreamerV2 and TIA-V2: the speed work of 01aaa38 (every method) and TIA's mask
#: fold and joint filter (c28fe8e, 74f3ab6) moved their numbers before the test of these versions
#: existed, under stored runs keyed 1. Dreamer and Dreamer-Inverse moved at 01aaa38 too, but every
#: run of theirs committed here was made after it and computes what this checkout computes, so they
#: stay at 1 (a store of yours holding runs of theirs made before 01aaa38, 2026-12-15, must be
#: cleared by hand).
LEARNER_VERSIONS = {"dreamer": "1", "tia": "2", "inverse": "1", "dreamerv2": "2", "tia_v2": "2"}
#: The version of the reference policies' numbers (random, servo: they use the envs only).
REFERENCE_VERSION = "1"


def learner_version(method: str) -> str:
    """The version of the numbers a run of ``method`` (a key of ``tia.config.METHODS``) computes."""
    if method not in LEARNER_VERSIONS:
        raise KeyError(f"no learner version for method {method!r}; valid choices: {', '.join(LEARNER_VERSIONS)}")
    return LEARNER_VERSIONS[method]
