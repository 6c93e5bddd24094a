import json
import math

import pandas as pd
import pytest

from pipeline.aggregate import COLUMNS
from pipeline import experiments
from pipeline.experiments import Evaluation, Experiment, Run
from pipeline.renderers import RENDERERS, Context
from pipeline.renderers.common import origin
from pipeline.renderers.curves import evaluation_noise, final_standard_error, last_fifth_move, seeds_for_converged_move
from pipeline.stats import expected_range, iqm_confidence_interval, welch_interval, welch_t_test
from tia.config import load


def final_returns(cells: dict[tuple[str, str], list[float]]) -> pd.DataFrame:
    rows = [{"method": method, "env": "dmc", "task": "cheetah_run", "background": background, "seed": seed,
             "source": "eval", "eval": "in_domain", "metric": "return", "value": value}
            for (method, background), values in cells.items() for seed, value in enumerate(values)]
    return pd.DataFrame(rows).reindex(columns=COLUMNS)


def test_t_test_compares_tia_with_dreamer_trained_on_the_same_background(store):
    tia, dreamer_video, dreamer_clean = [600.0, 610.0, 590.0], [300.0, 320.0, 310.0], [900.0, 910.0, 905.0]
    frame = final_returns({("tia", "video"): tia, ("dreamer", "video"): dreamer_video,
                           ("dreamer", "none"): dreamer_clean,
                           ("tia", "noise"): [500.0], ("dreamer", "noise"): [400.0]})
    table = render(store, "text_ttest", frame)
    assert table["header"][:2] == ["task", "background"]
    assert len(table["rows"]) == 2  # no TIA without background: nothing to test there
    video, noise = table["rows"]
    t, p, _ = welch_t_test(tia, dreamer_video)
    assert video[:4] == ["cheetah_run", "video", f"{t:.2f}", f"{p:.3f}"]
    assert video[-2:] == ["3/3", "t=2.21, p=0.061"]  # the paper's value, for video backgrounds
    assert noise == ["cheetah_run", "noise", "-", "-", "-", "1/1", "-"]  # too few seeds for a statistic
    assert table["cells"]["cheetah_run, video"] == {"tia": tia, "dreamer": dreamer_video}


def test_table4_gives_each_cells_iqm_and_each_tia_column_welchs_test_against_its_dreamer_column(store):
    cells = {("dreamer", 1): [150.0, 170.0, 160.0], ("tia", 1): [200.0, 210.0, 190.0],
             ("dreamer", 2): [100.0, 120.0, 140.0], ("tia", 2): [180.0], ("dreamer", 0): [230.0, 240.0, 235.0]}
    runs, rows = [], []
    for (method, distractors), values in cells.items():
        config = load([f"method={method}", f"model=manyworld_{method}", f"env.distractors={distractors}"])
        for seed, value in enumerate(values):
            key = f"{method}{distractors}-{seed}"
            runs.append(Run(f"method={method},env.distractors={distractors}", seed, config, key,
                            {"method": method, "distractors": distractors}))
            rows.append({"method": method, "distractors": distractors, "run": key, "seed": seed, "source": "eval",
                         "eval": "in_domain", "metric": "return", "value": value})
    experiment = Experiment("c", "", ["table4"], "paper", [0, 1, 2], runs, [Evaluation("in_domain", 10, {})], [], 0,
                            {})
    RENDERERS["table4"].render(Context(experiment, pd.DataFrame(rows).reindex(columns=COLUMNS), store, {}))
    table = json.loads((store.figure_dir("c") / "table4.json").read_text())
    assert table["header"] == ["Training condition", "Dreamer, 1", "TIA, 1", "Dreamer, 2", "TIA, 2", "Dreamer, 0"]
    by_label = {row[0]: row[1:] for row in table["rows"]}
    point, low, high = iqm_confidence_interval({"": cells[("tia", 1)]}, seed=0)
    assert by_label["IQM [95 % bootstrap CI], in-domain"][1] == f"{point:.1f} [{low:.1f}, {high:.1f}]"
    t, p, _ = welch_t_test(cells[("tia", 1)], cells[("dreamer", 1)])
    assert by_label["Welch's t-test, TIA vs Dreamer, in-domain"] == [
        "-", f"t = {t:.2f}, p = {p:.3f}", "-", "- (1/3 seeds)", "-"]  # TIA, 2 has one seed: no statistic
    difference, low, high = welch_interval(cells[("tia", 1)], cells[("dreamer", 1)])
    assert difference == 40.0 and low < 40.0 < high
    paper = "[paper 3.2]"  # the paper's TIA, 1 (246.1) - Dreamer, 1 (242.9), results/paper_reference.yaml
    assert by_label["TIA - Dreamer [95 % CI], in-domain"] == ["-", f"40.0 [{low:.1f}, {high:.1f}] {paper}", "-", "-",
                                                              "-"]


def curves(cells: dict[tuple[str, str, int], list[float]]) -> pd.DataFrame:
    """eval/return at two steps for each (method, background, num_videos) cell, one run per value."""
    rows = [{"method": method, "env": "dmc", "task": "cheetah_run", "background": background, "num_videos": videos,
             "seed": 0, "run": f"{method}-{background}-{videos}-{i}", "source": "train", "metric": "eval/return",
             "step": step, "value": value + step / 1000}
            for (method, background, videos), values in cells.items() for i, value in enumerate(values)
            for step in (1000, 2000)]
    return pd.DataFrame(rows).reindex(columns=COLUMNS)


def render(store, paper_id: str, frame: pd.DataFrame) -> dict:
    """Render one output from a long table; its JSON sidecar."""
    experiment = Experiment("c", "", [paper_id], "paper", [0], [], [Evaluation("in_domain", 10, {})], [], 0, {})
    context = Context(experiment, frame, store, {})
    assert RENDERERS[paper_id].has_data(context)
    RENDERERS[paper_id].render(context)
    return json.loads((store.figure_dir("c") / f"{paper_id}.json").read_text())


def lines(store, paper_id: str, frame: pd.DataFrame) -> dict[str, list[str]]:
    return render(store, paper_id, frame)["panels"]["cheetah_run"]


def test_curves_never_pool_two_conditions_of_one_method(store):
    frame = curves({("dreamer", "none", 0): [900.0, 910.0], ("dreamer", "video", 0): [300.0, 310.0],
                    ("tia", "video", 0): [600.0, 610.0]})
    assert lines(store, "fig6", frame) == {"Dreamer (none)": ["dreamer-none-0-0", "dreamer-none-0-1"],
                                           "Dreamer (video)": ["dreamer-video-0-0", "dreamer-video-0-1"],
                                           "TIA (video)": ["tia-video-0-0", "tia-video-0-1"]}
    assert set(lines(store, "fig10", frame)) == {"Dreamer (none)", "Dreamer (video)"}  # Dreamer only
    assert set(lines(store, "fig11", frame)) == {"TIA", "Dreamer"}  # video backgrounds only


def test_learning_curves_say_how_far_each_mean_curve_moves_over_the_last_fifth_of_training(store):
    rising = [{"step": step, "value": value, "run": run} for run, offset in (("a", -5.0), ("b", 5.0))
              for step, value in zip(range(0, 1001, 100), [0, 10, 20, 30, 40, 50, 60, 70, 90, 95, 100])
              for value in [value + offset]]  # two seeds around one mean: 90, 95, 100 in the last fifth
    assert last_fifth_move(pd.DataFrame(rising)) == pytest.approx(0.10)
    assert final_standard_error(pd.DataFrame(rising)) == pytest.approx(0.05)  # finals 95 and 105: 5 of 100
    assert last_fifth_move(pd.DataFrame([{"step": s, "value": 0.0, "run": "a"} for s in (0, 1)])) == 0.0
    frame = curves({("dreamer", "none", 0): [900.0], ("tia", "none", 0): [0.0]})  # +1 at step 2000
    provenance = render(store, "fig6", frame)
    assert provenance["last_fifth_move"]["cheetah_run"] == {"Dreamer": 0.0, "TIA": 0.0}
    assert provenance["final_standard_error"]["cheetah_run"] == {"Dreamer": None, "TIA": None}  # one seed each


def test_the_convergence_check_says_how_many_seeds_the_curves_scatter_would_need():
    last_fifth = {"a": [100.0, 110.0, 90.0], "b": [200.0, 190.0, 210.0]}  # at 800, 900, 1000
    part = pd.DataFrame([{"step": step, "value": value, "run": run} for run, late in last_fifth.items()
                         for step, value in zip(range(0, 1001, 100), [0.0] * 8 + late)])
    assert last_fifth_move(part) == 0.0  # the two seeds' swings cancel in this mean, not in general
    # each seed 10 about its own mean (4 degrees of freedom): 1.693 * 10 / sqrt(n) under 5 % of 150
    assert seeds_for_converged_move(part) == math.ceil((expected_range(3) * 10.0 / 7.5) ** 2) == 6
    steady = part.assign(value=part.groupby("step")["value"].transform("mean"))
    assert seeds_for_converged_move(steady) == 1
    assert seeds_for_converged_move(part.assign(value=0.0)) is None  # a final value of 0
    assert seeds_for_converged_move(part[part["step"].isin([0, 1000])]) is None  # one point per seed there


def test_the_convergence_check_says_what_move_evaluation_noise_alone_gives(store):
    steps = range(0, 1001, 100)  # the last fifth: 800, 900, 1000
    part = pd.DataFrame([{"step": step, "value": 100.0, "run": run} for run in ("a", "b") for step in steps])
    spread = pd.DataFrame([{"step": step, "run": run, "metric": metric, "value": value}
                           for run, std in (("a", 30.0), ("b", 40.0)) for step in steps
                           for metric, value in (("eval/return_std", std), ("eval/episodes", 10.0))])
    # a point's standard error: sqrt(30^2 / 10 + 40^2 / 10) / 2 = 7.906; three points range over 1.693 of it
    noise = evaluation_noise(part, spread)
    assert noise == pytest.approx(expected_range(3) * math.sqrt((900 + 1600) / 10) / 2 / 100)
    assert evaluation_noise(part, spread[spread["run"] == "a"]) is None  # a seed without its spread
    one_episode = spread.assign(value=spread["value"].where(spread["metric"] != "eval/episodes", 1.0))
    assert evaluation_noise(part, one_episode) is None  # one episode: no spread to measure
    frame = curves({("dreamer", "none", 0): [900.0]})
    frame = pd.concat([frame, frame.assign(metric="eval/return_std", value=50.0),
                       frame.assign(metric="eval/episodes", value=25.0)])
    provenance = render(store, "fig6", frame)  # one seed, evaluations at 1000 and 2000: the last fifth is 2000
    assert provenance["evaluation_noise"]["cheetah_run"] == {"Dreamer": 0.0}  # one point does not range
    assert provenance["last_fifth_move"]["cheetah_run"] == {"Dreamer": 0.0}  # its spread is not a curve


def test_video_count_figures_split_by_count(store):
    frame = curves({(m, "video", n): [float(n)] for m in ("dreamer", "tia") for n in (16, 64, 737)})
    assert lines(store, "fig9a", frame) == {"Dreamer": ["dreamer-video-16-0"], "TIA": ["tia-video-16-0"]}
    finals = frame[frame["step"] == 2000].assign(source="eval", eval="in_domain", metric="return")
    boxes = render(store, "fig9b", finals)["cells"]  # one box per method and count
    assert list(boxes) == [f"{m}\n{n} videos" for m in ("Dreamer", "TIA") for n in (16, 64, 737)]
    assert boxes["TIA\n737 videos"] == [739.0]


def test_an_outputs_origin_names_the_width_scale_of_its_budget():
    sources = {"runs": {"a": {"git_commit": "0123456789"}}}
    assert origin(experiments.load("model_capacity", ["budget=cpu"]), sources) == (
        "experiment model_capacity+budget-cpu, budget cpu, seeds 0, 1, model widths x0.25, commit 0123456")
    assert "widths" not in origin(experiments.load("model_capacity"), sources)


def test_an_outputs_origin_names_the_methods_each_commit_trained_when_there_are_several():
    experiment = experiments.load("mini_manyworld")
    key = {run.config.method.name: run.key for run in experiment.runs}
    sources = {"runs": {key["dreamer"]: {"git_commit": "aaaaaaa1"}, key["tia"]: {"git_commit": "bbbbbbb2"}}}
    assert origin(experiment, sources).endswith("commit aaaaaaa (Dreamer), bbbbbbb (TIA)")


def test_an_outputs_origin_names_the_machines_that_trained_its_runs_where_they_were_recorded():
    experiment = experiments.load("mini_manyworld")
    keys = [run.key for run in experiment.runs]
    unrecorded = {"runs": {key: {"git_commit": "aaaaaaa1"} for key in keys[:2]}}
    assert origin(experiment, unrecorded).endswith("commit aaaaaaa")
    sources = {"runs": {keys[0]: {"git_commit": "aaaaaaa1", "machines": ["AMD EPYC (AVX512)"]},
                        keys[1]: {"git_commit": "aaaaaaa1", "machines": ["AMD EPYC (AVX2)", "AMD EPYC (AVX512)"]}}}
    assert origin(experiment, sources).endswith("commit aaaaaaa, trained on AMD EPYC (AVX2), AMD EPYC (AVX512)")
    sources["runs"][keys[2]] = {"git_commit": "aaaaaaa1"}
    assert origin(experiment, sources).endswith("AMD EPYC (AVX512) (not recorded for 1 run)")


def test_tables_and_figures_name_methods_and_policies_as_their_registries_do(monkeypatch):
    from tia.config import METHODS, MethodEntry

    from pipeline.renderers.common import method_colour, policy_label

    assert [policy_label(name) for name in ("dreamer", "tia", "inverse", "random", "servo", "other")] == [
        "Dreamer", "TIA", "Dreamer-Inverse", "Random policy", "Servo policy", "other"]
    assert method_colour("tia") == METHODS["tia"].colour and method_colour("random") is None
    monkeypatch.setitem(METHODS, "planet", MethodEntry(object, "x:y", "PlaNet", "tab:purple"))
    assert (policy_label("planet"), method_colour("planet")) == ("PlaNet", "tab:purple")


def media_run(store, key: str, method: str, cell: str, **labels):
    """A finished run of ``method`` whose media dump (as tia.media writes it) the aggregates keep."""
    import numpy as np

    from pipeline.experiments import Run
    from pipeline.renderers.media import PANELS

    media = store.run_copies("c") / key / "media"
    media.mkdir(parents=True)
    frames = np.zeros((1, 4, 8, 8, 3), np.uint8)  # (B, T, H, W, 3)
    np.savez(media / "recon_00001000.npz", **{panel: frames for panel, _ in PANELS[method]})
    return Run(cell, 0, load([f"method={method}"]), key, {"method": method, "seed": 0, "distractors": None, **labels})


def test_reconstruction_rows_are_named_by_their_model_and_fig12_shows_every_tia_cell(store):
    runs = [media_run(store, "d", "dreamer", "dreamer"),
            media_run(store, "ok", "tia", "tia", lambda_radv=20000.0, lambda_os=0.25),
            media_run(store, "os", "tia", "tia,lambda_os=2.5", lambda_radv=20000.0, lambda_os=2.5),
            media_run(store, "radv", "tia", "tia,lambda_radv=200", lambda_radv=200.0, lambda_os=0.25)]
    experiment = Experiment("c", "", ["fig5", "fig12"], "paper", [0], runs, [], [], 0, {})
    context = Context(experiment, pd.DataFrame(columns=COLUMNS), store, {"runs": {run.key: {} for run in runs}})
    for paper_id in ("fig5", "fig12"):
        assert RENDERERS[paper_id].has_data(context)
        RENDERERS[paper_id].render(context)
    fig5 = json.loads((store.figure_dir("c") / "fig5.json").read_text())
    assert len(fig5) == 2 + 6  # every row its own name: two "observation" rows would collide here
    assert {"Dreamer: observation", "Dreamer: reconstruction", "TIA: observation", "TIA: mask"} <= set(fig5)
    assert {row["run"] for row in fig5.values()} == {"d", "ok"}  # one run per method
    fig12 = json.loads((store.figure_dir("c") / "fig12.json").read_text())
    assert len(fig12) == 3 * 6  # every TIA cell, each with its six panels, no two rows alike
    assert {name for name in fig12 if name.endswith(": task model")} == {
        "TIA λ_Radv=20000, λ_Os=0.25: task model", "TIA λ_Radv=20000, λ_Os=2.5: task model",
        "TIA λ_Radv=200, λ_Os=0.25: task model"}
    dreamer_only = Context(Experiment("c", "", ["fig12"], "paper", [0], runs[:1], [], [], 0, {}),
                           context.frame, store, context.sources)
    assert not RENDERERS["fig12"].has_data(dreamer_only)


def test_pixel_shares_show_random_frames_and_every_policys_evaluation_episodes(store):
    share = {"env": "dmc", "background": "video", "eval": "in_domain", "metric": "background_share", "seed": 0}
    frame = pd.DataFrame([{**share, "source": "reference", "method": "random", "task": "walker_run", "value": 0.5},
                          {**share, "source": "eval", "method": "dreamer", "task": "walker_run", "value": 0.6},
                          {**share, "source": "eval", "method": "dreamer", "task": "walker_walk", "value": 0.7},
                          ]).reindex(columns=COLUMNS)
    table = render(store, "text_pixel_share", frame)
    assert table["header"] == ["domain", "paper", "random policy, 100 frames rendered now",
                               "Random policy, in-domain evaluation episodes", "Dreamer, in-domain evaluation episodes"]
    walker = next(row for row in table["rows"] if row[0] == "walker")
    assert walker[1] == "63 %" and walker[3:] == ["50 %", "65 ± 7 % (n=2)"]
    assert next(row for row in table["rows"] if row[0] == "cheetah")[3:] == ["-", "-"]


def test_a_figure_labels_its_axes_once_and_has_one_legend_with_every_line():
    from pipeline.renderers.curves import finish_figure, panel_grid

    fig, axes = panel_grid(7, columns=5)  # two rows: 5 panels, then 2
    for i, ax in enumerate(axes):
        ax.plot([0, 1], [0, 1], label="Dreamer")
        if i % 2:
            ax.plot([0, 1], [1, 0], label="TIA")
        ax.legend()
    finish_figure(fig, axes, "env steps", "return", "title")
    assert [ax.get_ylabel() for ax in axes] == ["return", "", "", "", "", "return", ""]
    assert [ax.get_xlabel() for ax in axes] == ["", "", "env steps", "env steps", "env steps", "env steps",
                                                "env steps"]
    assert all(ax.get_legend() is None for ax in axes)
    (legend,) = fig.legends
    assert [text.get_text() for text in legend.get_texts()] == ["Dreamer", "TIA"]


def test_fig7_has_a_panel_per_game_with_the_published_baselines_where_the_reference_has_them(store):
    rows = [{"method": method, "env": "atari", "task": game, "seed": seed, "run": f"{game}-{method}-{seed}",
             "source": "eval", "eval": "in_domain", "metric": "return", "value": 10.0 * seed}
            for game in ("demon_attack", "pong") for method in ("dreamerv2", "tia_v2") for seed in (0, 1)]
    sidecar = render(store, "fig7", pd.DataFrame(rows).reindex(columns=COLUMNS))
    assert sidecar["runs"]["pong/tia_v2"] == ["pong-tia_v2-0", "pong-tia_v2-1"] and len(sidecar["runs"]) == 4
    assert sidecar["baselines"] == {"demon_attack": {"DQN, 200M frames": 6361.58, "Rainbow, 200M frames": 17071.26},
                                    "pong": {}}  # the reference file has the paper's three games only
