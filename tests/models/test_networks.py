import pytest
import torch
from torch.utils._python_dispatch import TorchDispatchMode

from tia.agents.agent import Agent
from tia.config import load
from tia.models.networks import ConvDecoder, ConvEncoder, count_parameters


@pytest.mark.parametrize("size, depth, features", [(64, 45, 32 * 45), (32, 16, 8 * 16)])
def test_encoder_decoder_shapes(size, depth, features):
    encoder = ConvEncoder(depth, size)
    decoder = ConvDecoder(230, depth, size, out_channels=6)
    obs = torch.rand(2, 3, size, size, 3) - 0.5  # (B, T, H, W, C)
    embed = encoder(obs)
    assert embed.shape == (2, 3, features) == (2, 3, encoder.out_dim)
    assert decoder(torch.randn(2, 3, 230)).shape == (2, 3, size, size, 6)


@pytest.mark.parametrize("size", [32, 64])
def test_encoder_output_equals_its_convolutions(size):
    # At 32x32 the last conv covers its 3x3 input and runs as a matmul: same values as the conv.
    torch.manual_seed(0)
    encoder = ConvEncoder(8, size)
    obs = torch.rand(5, size, size, 3) - 0.5
    x = obs.permute(0, 3, 1, 2)
    for conv in encoder.convs:
        x = torch.relu(conv(x))
    torch.testing.assert_close(encoder(obs), x.reshape(5, -1))


def test_unsupported_image_size():
    with pytest.raises(ValueError, match="image size 48 not supported; valid: \\[32, 64\\]"):
        ConvEncoder(16, 48)


def dmc_agent(method: str, action_dim: int = 6, *overrides: str) -> Agent:
    config = load([f"method={method}", f"model=dmc_{method}", "env.image_size=64", *overrides])
    return Agent(config, (64, 64, 3), action_dim)


def test_paper_dmc_sizes_match_the_original_parameter_counts():
    # Reference section 7 (computed from the original's layer shapes, A = 6).
    dreamer = dmc_agent("dreamer").parameter_counts()
    assert dreamer["world_model"] == 10_272_329
    assert (dreamer["actor"], dreamer["value"]) == (616_412, 451_601)
    tia = dmc_agent("tia").parameter_counts()
    assert tia["world_model"] == 10_089_662
    assert {k: tia[k] for k in ("model", "distractor", "decode", "adversary")} == {
        "model": 1_228_631, "distractor": 3_517_687, "decode": 5_090_143, "adversary": 253_201}
    assert dmc_agent("inverse").parameter_counts()["world_model"] == 3_510_917


def test_dreamer_module_sizes_at_the_paper_size():
    wm = dmc_agent("dreamer").world_model
    assert count_parameters(wm.task.encoder) == 1_363_635
    assert count_parameters(wm.task.rssm) == 1_112_075
    assert count_parameters(wm.decoder) == 7_505_418
    assert count_parameters(wm.reward) == 291_201


def test_action_dim_only_enters_the_prior_and_the_actor():
    assert dmc_agent("dreamer", 1).parameter_counts()["world_model"] == 10_270_914
    assert dmc_agent("tia", 4).parameter_counts()["world_model"] == 10_088_862


def test_manyworld_sizes_are_about_one_million_and_matched():
    dreamer = Agent(load(["method=dreamer"]), (32, 32, 3), 2).parameter_counts()["world_model"]
    tia = Agent(load(["method=tia"]), (32, 32, 3), 2).parameter_counts()["world_model"]
    assert 0.9e6 < dreamer < 1.1e6 and 0.9e6 < tia < 1.1e6
    assert abs(dreamer - tia) / dreamer < 0.1


def test_width_multiplier_scales_every_width():
    half = dmc_agent("dreamer", 6, "model.width=0.5").parameter_counts()["world_model"]
    double = dmc_agent("dreamer", 6, "model.width=2.0").parameter_counts()["world_model"]
    assert 0.2 < half / 10_272_329 < 0.3  # parameters grow with width squared
    assert 3.5 < double / 10_272_329 < 4.5


@pytest.mark.parametrize("method", ["dreamer", "tia"])
def test_width_scale_multiplies_the_width_multiplier(method):
    counts = [dmc_agent(method, 6, *overrides).parameter_counts()["world_model"]
              for overrides in (["model.width=0.5"], ["model.width=2.0", "model.width_scale=0.25"])]
    assert counts[0] == counts[1]


@pytest.mark.parametrize("size", [32, 64])
def test_decoder_equals_the_plain_transposed_convolutions(size):
    decoder = ConvDecoder(40, 6, size, 3)
    feat = torch.randn(5, 40)
    x = decoder.dense(feat).reshape(5, -1, 1, 1)
    for i, deconv in enumerate(decoder.deconvs):
        x = deconv(x)
        x = torch.relu(x) if i < 3 else x
    torch.testing.assert_close(decoder(feat), x.permute(0, 2, 3, 1), rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("size", [32, 64])
def test_a_channel_map_folded_into_the_decoder_maps_its_images(size):
    decoder = ConvDecoder(40, 6, size, 4)
    feat, channel_map = torch.randn(5, 40), torch.randn(2, 4)
    torch.testing.assert_close(decoder(feat, channel_map), decoder(feat) @ channel_map.T, rtol=1e-5, atol=1e-5)


class _ReluBackwardStrides(TorchDispatchMode):
    """Records the strides of (gradient, saved output) at every ReLU backward."""

    def __init__(self):
        super().__init__()
        self.calls = []

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        if func is torch.ops.aten.threshold_backward.default:
            self.calls.append((args[0].stride(), args[1].stride()))
        return func(*args, **(kwargs or {}))


@pytest.mark.parametrize("size", [32, 64])
def test_every_relu_backward_sees_one_memory_layout(size):
    # Mixed layouts (channels-last gradient, contiguous output or the reverse) make ReLU's backward
    # 10-25x slower: the encoder's matmul layer and the decoder's first layer used to mix them.
    encoder, decoder = ConvEncoder(6, size), ConvDecoder(40, 6, size)
    with _ReluBackwardStrides() as mode:
        decoder(encoder(torch.rand(5, size, size, 3))[:, :40]).square().sum().backward()
    assert len(mode.calls) == 7  # four encoder layers, three hidden decoder layers
    assert all(grad == saved for grad, saved in mode.calls), mode.calls


def test_dreamerv2_atari_networks_match_the_original_parameter_counts():
    """Reference section 7, Atari: 64x64x1 frames, ELU, depth 48 (task) and 16 (distractor), feat 1624."""
    from tia.models.networks import MLP

    assert count_parameters(ConvEncoder(48, 64, channels=1, activation="elu")) == 1_549_776
    assert count_parameters(ConvEncoder(16, 64, channels=1, activation="elu")) == 172_528
    assert count_parameters(ConvDecoder(1624, 48, 64, out_channels=2, activation="elu")) == 10_499_282  # mask decoders
    assert count_parameters(ConvDecoder(1624, 16, 64, out_channels=2, activation="elu")) == 1_722_098
    assert count_parameters(ConvDecoder(1624, 16, 64, out_channels=1, activation="elu")) == 1_721_521
    assert count_parameters(MLP(1624, 1, 400, 4)) == 1_131_601  # reward, discount and both adversaries


def test_the_activation_is_applied_and_checked():
    torch.manual_seed(0)
    relu, elu = ConvEncoder(4, 32), ConvEncoder(4, 32, activation="elu")
    elu.load_state_dict(relu.state_dict())
    obs = torch.rand(2, 32, 32, 3) - 0.5
    assert not torch.equal(relu(obs), elu(obs)) and (relu(obs) >= 0).all() and (elu(obs) < 0).any()
    with pytest.raises(ValueError, match="unknown activation 'gelu'; valid choices: relu, elu"):
        ConvDecoder(8, 4, 32, activation="gelu")
