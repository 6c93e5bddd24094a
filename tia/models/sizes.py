"""Layer widths of one run after the width multipliers (``model.width`` times ``model.width_scale``)."""

from __future__ import annotations

from dataclasses import dataclass

from tia.config import ModelConfig


@dataclass(frozen=True)
class Sizes:
    """Widths of one latent model (a Dreamer model, or one half of TIA) and its MLP heads."""

    cnn_depth: int
    deter: int
    stoch: int
    units: int


def _scale(value: int, width: float) -> int:
    return max(1, round(value * width))


def _multiplier(model: ModelConfig) -> float:
    return model.width * model.width_scale


def task_sizes(model: ModelConfig) -> Sizes:
    w = _multiplier(model)
    return Sizes(_scale(model.cnn_depth, w), _scale(model.deter, w), _scale(model.stoch, w), _scale(model.units, w))


def distractor_sizes(model: ModelConfig) -> Sizes:
    """TIA's distractor model (a validated config has all of tia.config.DISTRACTOR_SIZE_KEYS for TIA)."""
    w = _multiplier(model)
    return Sizes(_scale(model.distractor_cnn_depth, w), _scale(model.distractor_deter, w),
                 _scale(model.distractor_stoch, w), _scale(model.units, w))
