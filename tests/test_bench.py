from tia.bench import main


def test_bench_prints_every_figure_of_the_update(capsys):
    assert main(["--sizes", "manyworld", "--methods", "dreamer,tia", "--batch", "2x8", "--repeats", "1",
                 "--env-steps", "20", "--sections", "learner", "--devices", "cpu"]) == 0
    out = capsys.readouterr().out
    for column in ("wm_update_s", "behaviour_update_s", "updates_per_s", "train_step_s", "achieved_gflops",
                   "matmul_gflops", "fraction_of_matmul", "collect_env_steps_per_s", "peak_rss_gib"):
        assert column in out
    assert out.count("| manyworld |") == 2 and "error" not in out
