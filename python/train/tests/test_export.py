"""Export and loading: round trip, and every kind of bad model folder refused in one line."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest
import safetensors.torch
import torch

from bilate.dataset import Normalizer
from bilate.export import (
    FORMAT_VERSION,
    HEADER_FILE,
    WEIGHTS_FILE,
    ModelError,
    ModelHeader,
    export_model,
    load_model,
    read_header,
)
from bilate.models import LstmModel, ModelConfig


def make_model(
    folder: Path,
    method: str = "sm-4ch",
    target: str = "absolute",
    seed: int = 0,
    hidden_size: int = 8,
    initial_state: str = "zero",
) -> LstmModel:
    """Export a random model (small by default); returns the in-memory network. A learned
    initial state gets random (non-zero) `h0`, `c0`."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    config = ModelConfig.for_method(method, hidden_size=hidden_size, initial_state=initial_state)
    model = LstmModel(config).eval()
    if model.h0 is not None and model.c0 is not None:
        with torch.no_grad():
            model.h0.uniform_(-0.9, 0.9)
            model.c0.normal_(0.0, 1.0)
    dims = config.input_dim
    header = ModelHeader(
        method=method,
        target=target,
        config=config,
        input_norm=Normalizer.fit(rng.normal(size=(100, dims))),
        target_norm=Normalizer.fit(rng.normal(size=(100, dims))),
        training={"test": True},
    )
    export_model(model, header, folder)
    return model


def refused(folder: Path) -> str:
    with pytest.raises(ModelError) as info:
        load_model(folder)
    message = str(info.value)
    assert "\n" not in message
    return message


def test_round_trip_gives_identical_predictions(tmp_path: Path) -> None:
    model = make_model(tmp_path / "m", "sm-wo-force", "residual")
    loaded = load_model(tmp_path / "m")
    assert loaded.header.method == "sm-wo-force" and loaded.header.target == "residual"
    assert loaded.header.config == model.config
    x = torch.randn(2, 25, 6)
    with torch.no_grad():
        assert torch.equal(loaded.model(x)[0], model(x)[0])
    header = json.loads((tmp_path / "m" / HEADER_FILE).read_text())
    assert header["format_version"] == FORMAT_VERSION
    assert (header["period_s"], header["horizon_s"]) == (0.02, 0.02)
    assert header["input_dim"] == header["output_dim"] == 6
    assert len(header["normalization"]["target"]["scale"]) == 6
    # Weights are float32 safetensors with the documented names.
    tensors = safetensors.torch.load_file(tmp_path / "m" / WEIGHTS_FILE)
    assert tensors["lstm.weight_ih_l0"].shape == (32, 6)
    assert all(t.dtype == torch.float32 for t in tensors.values())


def test_missing_folder_and_missing_model_json(tmp_path: Path) -> None:
    assert "no such model folder" in refused(tmp_path / "nope")
    make_model(tmp_path / "m")
    (tmp_path / "m" / HEADER_FILE).unlink()
    assert "missing model.json" in refused(tmp_path / "m")


@pytest.mark.parametrize("kind", ["torch-zip", "torch-legacy-pickle", "plain-pickle", "garbage"])
def test_pickles_and_non_safetensors_are_refused_without_unpickling(
    tmp_path: Path, kind: str
) -> None:
    model = make_model(tmp_path / "m")
    weights = tmp_path / "m" / WEIGHTS_FILE
    if kind == "torch-zip":
        torch.save(model.state_dict(), weights)
    elif kind == "torch-legacy-pickle":
        torch.save(model.state_dict(), weights, _use_new_zipfile_serialization=False)
    elif kind == "plain-pickle":
        # Unpickling this would raise from inside pickle; the loader must not get that far.
        weights.write_bytes(pickle.dumps(_Boom()))
    else:
        weights.write_bytes(b"not a tensor file at all, just text")
    message = refused(tmp_path / "m")
    assert WEIGHTS_FILE in message
    expected = {
        "torch-zip": "zip archive",
        "torch-legacy-pickle": "pickle",
        "plain-pickle": "pickle",
        "garbage": "not a safetensors file",
    }[kind]
    assert expected in message


class _Boom:
    def __reduce__(self) -> tuple:
        return (_explode, ())


def _explode() -> None:
    raise AssertionError("the loader unpickled the weights file")


def test_weights_that_disagree_with_model_json_dims_are_refused(tmp_path: Path) -> None:
    make_model(tmp_path / "nine", "sm-4ch")
    make_model(tmp_path / "six", "sm-wo-force")
    (tmp_path / "nine" / WEIGHTS_FILE).write_bytes((tmp_path / "six" / WEIGHTS_FILE).read_bytes())
    message = refused(tmp_path / "nine")
    assert "lstm.weight_ih_l0" in message and "[32, 6]" in message and "[32, 9]" in message


def test_model_json_dims_that_disagree_with_the_method_are_refused(tmp_path: Path) -> None:
    make_model(tmp_path / "m", "ss-4ch")
    path = tmp_path / "m" / HEADER_FILE
    header = json.loads(path.read_text())
    header["input_dim"] = header["output_dim"] = 6
    path.write_text(json.dumps(header))
    message = refused(tmp_path / "m")
    assert HEADER_FILE in message and "ss-4ch" in message


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_weights_are_refused(tmp_path: Path, bad: float) -> None:
    make_model(tmp_path / "m")
    weights = tmp_path / "m" / WEIGHTS_FILE
    tensors = safetensors.torch.load_file(weights)
    tensors["lstm.weight_hh_l1"][3, 4] = bad
    safetensors.torch.save_file(tensors, weights)
    message = refused(tmp_path / "m")
    assert "lstm.weight_hh_l1" in message and "NaN or Inf" in message


def test_wrong_dtype_missing_and_extra_tensors_are_refused(tmp_path: Path) -> None:
    make_model(tmp_path / "m")
    weights = tmp_path / "m" / WEIGHTS_FILE
    good = safetensors.torch.load_file(weights)
    safetensors.torch.save_file({**good, "head.bias": good["head.bias"].double()}, weights)
    assert "float64" in refused(tmp_path / "m")
    safetensors.torch.save_file({k: v for k, v in good.items() if k != "head.bias"}, weights)
    assert "missing tensor 'head.bias'" in refused(tmp_path / "m")
    safetensors.torch.save_file({**good, "extra": torch.zeros(1)}, weights)
    assert "unexpected tensor 'extra'" in refused(tmp_path / "m")


@pytest.mark.parametrize(
    ("edit", "says"),
    [
        ({"format_version": 2}, "unknown format_version 2"),
        ({"format_version": "1"}, "unknown format_version '1'"),
        ({"format": "torch"}, "format is 'torch'"),
        ({"surprise": 1}, "unknown key 'surprise'"),
        ({"period_s": -0.02}, "period_s must be positive"),
        ({"method": "sm-9ch"}, "unknown method"),
        ({"gate_order": "iofg"}, "gate_order"),
    ],
)
def test_bad_headers_are_refused(tmp_path: Path, edit: dict, says: str) -> None:
    make_model(tmp_path / "m")
    path = tmp_path / "m" / HEADER_FILE
    header = json.loads(path.read_text())
    header.update(edit)
    path.write_text(json.dumps(header))
    message = refused(tmp_path / "m")
    assert says in message and HEADER_FILE in message
    with pytest.raises(ModelError):
        read_header(tmp_path / "m")


def test_normalizer_of_the_wrong_length_is_refused(tmp_path: Path) -> None:
    make_model(tmp_path / "m")
    path = tmp_path / "m" / HEADER_FILE
    header = json.loads(path.read_text())
    header["normalization"]["input"]["offset"].pop()
    path.write_text(json.dumps(header))
    assert "normalizer offset and scale" in refused(tmp_path / "m")


def test_not_json_is_refused(tmp_path: Path) -> None:
    make_model(tmp_path / "m")
    (tmp_path / "m" / HEADER_FILE).write_text("{ not json")
    assert "cannot read JSON" in refused(tmp_path / "m")
