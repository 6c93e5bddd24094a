import numpy as np

from tia.envs import pixel_share, preview


def test_pixel_share_table_covers_every_paper_domain(capsys):
    assert pixel_share.main(["--frames", "2"]) == 0
    out = capsys.readouterr().out
    for domain in ("cheetah", "walker", "hopper", "cartpole", "finger", "reacher", "ball_in_cup"):
        assert domain in out
    assert "83%" in out  # the paper's Cheetah figure, shown beside ours


def test_pixel_shares_are_fractions_and_masks_agree_roughly():
    color = pixel_share.pixel_share("cheetah_run", "color", 2, 0)
    exact = pixel_share.pixel_share("cheetah_run", "segmentation", 2, 0)
    assert 0.3 < color < 1 and 0.3 < exact < 1 and abs(color - exact) < 0.2


def test_preview_writes_a_contact_sheet_and_a_video(tmp_path):
    out = tmp_path / "sheet"
    assert preview.main(["env=dmc", "env.task=cheetah_run", "env.background=noise", "frames=9", f"out={out}"]) == 0
    from PIL import Image

    sheet = np.asarray(Image.open(out.with_suffix(".png")))
    assert sheet.shape == (2 * 64 * 2, 8 * 64 * 2, 3)
    assert out.with_suffix(".mp4").stat().st_size > 1000


def test_preview_shows_grayscale_atari_frames_and_refuses_unknown_options(tmp_path, capsys):
    out = tmp_path / "atari"
    assert preview.main(["env=atari", "env.game=pong", "frames=3", f"out={out}"]) == 0
    from PIL import Image

    sheet = np.asarray(Image.open(out.with_suffix(".png")))
    assert sheet.shape == (64 * 2, 8 * 64 * 2, 3) and np.array_equal(sheet[..., 0], sheet[..., 2])
    assert preview.main(["method=tia"]) == 2
    assert "unknown option 'method'; valid: env, frames, out, seed, env.<key>" in capsys.readouterr().err
    assert preview.main(["frames=many"]) == 2
    assert "'frames' must be an integer, got 'many'" in capsys.readouterr().err
