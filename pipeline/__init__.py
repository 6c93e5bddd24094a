"""The pipeline: experiments (configs/experiment) expanded into a DAG of train -> evaluate ->
aggregate -> tables/figures, run locally or on Slurm, cached by content. It uses the learner only
through ``tia.train.train``, ``tia.evaluate`` and the run-directory contract (``tia.rundir``)."""
