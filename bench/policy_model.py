"""Writes a paper-size (2×50 LSTM) SM-4CH model with seeded random weights, for timing one
policy step without training first (`make bench`: `bilate-policy-host bench --model OUT`).
    .venv/bin/python bench/policy_model.py OUT_DIR
"""

from __future__ import annotations

import sys

import numpy as np
import torch
from bilate.dataset import Normalizer
from bilate.export import ModelHeader, export_model
from bilate.models import LstmModel, ModelConfig


def main() -> None:
    torch.manual_seed(0)
    config = ModelConfig.for_method("sm-4ch")
    model = LstmModel(config).eval()
    sample = np.random.default_rng(0).normal(scale=0.5, size=(200, config.input_dim))
    header = ModelHeader(
        method="sm-4ch",
        target="residual",
        config=config,
        input_norm=Normalizer.fit(sample),
        target_norm=Normalizer.fit(0.01 * sample),
        training={"bench": "untrained, seed 0"},
    )
    print(export_model(model, header, sys.argv[1]))


if __name__ == "__main__":
    main()
