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
LEARNER_VERSIONS = {"dreamer": "1", "tia": "1", "inverse": "1", "dreamerv2": "1", "tia_v2": "1"}
#: The version of the reference policies' numbers (random, servo: they use the envs only).
REFERENCE_VERSION = "1"


def learner_version(method: str) -> str:
    """The version of the numbers a run of ``method`` (a key of ``tia.config.METHODS``) computes."""
    if method not in LEARNER_VERSIONS:
        raise KeyError(f"no learner version for method {method!r}; valid choices: {', '.join(LEARNER_VERSIONS)}")
    return LEARNER_VERSIONS[method]
