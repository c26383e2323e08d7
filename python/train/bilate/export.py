"""Model export and loading: `MODEL_DIR/model.safetensors` + `MODEL_DIR/model.json` (DESIGN §5).

Nothing here unpickles: the weights are read with `safetensors` only, and a file that is a
pickle or a zip archive (`torch.save` output) is refused before any parsing. The Rust crate
`crates/policy` reads the same two files and applies the same checks.

`model.safetensors`: float32 tensors named as `LstmModel`'s state dict (gates i, f, g, o
stacked along dim 0, PyTorch's order; H = hidden_size, D = input_dim, k = 0..num_layers-1):

    lstm.weight_ih_l{k}  [4H, D (k = 0) or H]    lstm.bias_ih_l{k}  [4H]
    lstm.weight_hh_l{k}  [4H, H]                 lstm.bias_hh_l{k}  [4H]
    head.weight          [output_dim, H]         head.bias          [output_dim]
    h0, c0               [num_layers, H]         only with initial_state "learned"

`model.json` (format "bilate.lstm", format_version 1), every key required but
`initial_state`, no others:

    format           "bilate.lstm"
    format_version   1
    method           "sm-4ch" | "ss-4ch" | "sm-wo-force"
    target           "absolute" | "residual" (see bilate.dataset)
    input_dim        9, or 6 for sm-wo-force (slave θ, θ̇[, τ])
    output_dim       = input_dim
    period_s         model period [s] (0.02): one step per period
    horizon_s        prediction horizon [s] (0.02): the output is the state this much later
    hidden_size      LSTM units per layer (50)
    num_layers       LSTM layers (2)
    gate_order       "ifgo" (PyTorch's gate order in the stacked weights)
    weights_file     "model.safetensors"
    weights_dtype    "float32"
    normalization    {"input": N, "target": N}; N = bilate.normalizer.Normalizer.to_dict():
                     kind, offset, scale (z = (x - offset) / scale), mean, std, min, max, count
    training         free-form summary object (epochs, losses, data, seed, wall time, ...)
    code_version     bilate version that wrote the file
    initial_state    optional: "learned" (each trial's LSTM state starts at the tensors h0,
                     c0, row k = layer k) or "zero" (the default when absent: zeros, the
                     paper); written only when "learned", so zero-state files are as before

Model semantics: z = normalize_input(x); ẑ = LSTM(z) (state carried from h0, c0 or zeros); ŷ =
denormalize_target(ẑ), plus `residual_base(method, x)` when target is "residual".
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import safetensors.torch
import torch

from bilate import __version__
from bilate.dataset_config import TARGETS
from bilate.dataset_errors import DatasetError
from bilate.methods import input_dim, parse_method
from bilate.models import LstmModel, ModelConfig, ModelConfigError, tensor_shapes
from bilate.normalizer import Normalizer

FORMAT = "bilate.lstm"
"""Value of model.json's "format"."""
FORMAT_VERSION = 1
"""The model.json format version this code reads and writes."""
HEADER_FILE = "model.json"
"""Header file name inside a model folder."""
WEIGHTS_FILE = "model.safetensors"
"""Weights file name inside a model folder."""
GATE_ORDER = "ifgo"
"""Gate order of the stacked LSTM weights (PyTorch)."""
WEIGHTS_DTYPE = "float32"
"""The only weights dtype."""

_HEADER_KEYS = (
    "format",
    "format_version",
    "method",
    "target",
    "input_dim",
    "output_dim",
    "period_s",
    "horizon_s",
    "hidden_size",
    "num_layers",
    "gate_order",
    "weights_file",
    "weights_dtype",
    "normalization",
    "training",
    "code_version",
)
_OPTIONAL_KEYS = ("initial_state",)


class ModelError(Exception):
    """A model folder that cannot be loaded or written; the message is one line, naming the file."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))


@dataclass(frozen=True)
class ModelHeader:
    """The contents of model.json (see the module docstring)."""

    method: str
    """Learning method: "sm-4ch", "ss-4ch" or "sm-wo-force"."""
    target: str
    """"absolute" or "residual"."""
    config: ModelConfig
    """Dimensions and LSTM size."""
    input_norm: Normalizer
    """Normalisation of the raw inputs."""
    target_norm: Normalizer
    """Normalisation of the raw targets (residuals for target "residual")."""
    period_s: float = 0.02
    """Model period [s]."""
    horizon_s: float = 0.02
    """Prediction horizon [s]."""
    training: dict[str, Any] = field(default_factory=dict)
    """Training summary (free-form, JSON-able)."""
    code_version: str = __version__
    """bilate version that wrote the model."""

    def __post_init__(self) -> None:
        parse_method(self.method, ModelError)
        if self.target not in TARGETS:
            raise ModelError(f"unknown target {self.target!r}")
        dims = input_dim(self.method)
        if self.config.input_dim != dims or self.config.output_dim != dims:
            raise ModelError(
                f"method {self.method} needs {dims} → {dims} dims, model has "
                f"{self.config.input_dim} → {self.config.output_dim}"
            )
        if self.input_norm.dims != dims or self.target_norm.dims != dims:
            raise ModelError(
                f"normalization has {self.input_norm.dims} input / {self.target_norm.dims} "
                f"target channels, expected {dims}"
            )
        for name in ("period_s", "horizon_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ModelError(f"{name} must be a number, got {value!r}")
            if not math.isfinite(value) or value <= 0:
                raise ModelError(f"{name} must be positive and finite, got {value!r}")
        if not isinstance(self.training, dict):
            raise ModelError("training must be a JSON object")
        if not isinstance(self.code_version, str):
            raise ModelError("code_version must be a string")

    def to_json(self) -> dict[str, Any]:
        """The model.json object."""
        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "method": self.method,
            "target": self.target,
            "input_dim": self.config.input_dim,
            "output_dim": self.config.output_dim,
            "period_s": self.period_s,
            "horizon_s": self.horizon_s,
            "hidden_size": self.config.hidden_size,
            "num_layers": self.config.num_layers,
            "gate_order": GATE_ORDER,
            "weights_file": WEIGHTS_FILE,
            "weights_dtype": WEIGHTS_DTYPE,
            "normalization": {
                "input": self.input_norm.to_dict(),
                "target": self.target_norm.to_dict(),
            },
            "training": self.training,
            "code_version": self.code_version,
        } | ({"initial_state": "learned"} if self.config.initial_state == "learned" else {})

    @classmethod
    def from_json(cls, data: Any) -> ModelHeader:
        """Parse and check a model.json object; raises `ModelError` (without the file name)."""
        if not isinstance(data, dict):
            raise ModelError("not a JSON object")
        if data.get("format") != FORMAT:
            raise ModelError(f"format is {data.get('format')!r}, expected {FORMAT!r}")
        version = data.get("format_version")
        if version != FORMAT_VERSION or isinstance(version, bool):
            raise ModelError(
                f"unknown format_version {version!r} (this bilate reads {FORMAT_VERSION})"
            )
        missing = [k for k in _HEADER_KEYS if k not in data]
        if missing:
            raise ModelError(f"missing key {missing[0]!r}")
        unknown = sorted(set(data) - set(_HEADER_KEYS) - set(_OPTIONAL_KEYS))
        if unknown:
            raise ModelError(f"unknown key {unknown[0]!r}")
        for key, expected in (
            ("gate_order", GATE_ORDER),
            ("weights_file", WEIGHTS_FILE),
            ("weights_dtype", WEIGHTS_DTYPE),
        ):
            if data[key] != expected:
                raise ModelError(f"{key} is {data[key]!r}, expected {expected!r}")
        norm = data["normalization"]
        if not isinstance(norm, dict) or set(norm) != {"input", "target"}:
            raise ModelError('normalization must be an object with keys "input" and "target"')
        try:
            config = ModelConfig(
                input_dim=data["input_dim"],
                output_dim=data["output_dim"],
                hidden_size=data["hidden_size"],
                num_layers=data["num_layers"],
                initial_state=data.get("initial_state", "zero"),
            )
            norms = {}
            for side in ("input", "target"):
                if not isinstance(norm[side], dict):
                    raise ModelError(f"normalization.{side} must be an object")
                norms[side] = Normalizer.from_dict(norm[side])
        except (ModelConfigError, DatasetError, TypeError) as exc:
            raise ModelError(str(exc)) from None
        return cls(
            method=data["method"],
            target=data["target"],
            config=config,
            input_norm=norms["input"],
            target_norm=norms["target"],
            period_s=data["period_s"],
            horizon_s=data["horizon_s"],
            training=data["training"],
            code_version=data["code_version"],
        )


@dataclass
class LoadedModel:
    """A model folder loaded and checked: header + network (CPU, float32, eval mode)."""

    path: Path
    """The model folder."""
    header: ModelHeader
    """model.json."""
    model: LstmModel
    """The network with the exported weights."""


def _write_atomic(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as stream:
            stream.write(data)
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; a model is an ordinary readable file
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def export_model(model: LstmModel, header: ModelHeader, out_dir: str | os.PathLike[str]) -> Path:
    """Write `out_dir/model.safetensors` then `out_dir/model.json` (each atomically).

    model.json is written last, so a folder with a model.json has its weights. Returns the
    folder. The weights are checked as `load_model` would (shapes, finite) before writing.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if model.config != header.config:
        raise ModelError(f"{out}: model config {model.config} differs from the header's")
    tensors = {
        name: t.detach().to("cpu", torch.float32).contiguous().clone()
        for name, t in model.state_dict().items()
    }
    _check_tensors(out / WEIGHTS_FILE, tensors, header.config)
    metadata = {"format": "pt", "bilate.format": FORMAT, "bilate.format_version": "1"}
    _write_atomic(out / WEIGHTS_FILE, safetensors.torch.save(tensors, metadata=metadata))
    text = json.dumps(header.to_json(), indent=2, allow_nan=False) + "\n"
    _write_atomic(out / HEADER_FILE, text.encode())
    return out


def _check_tensors(path: Path, tensors: dict[str, torch.Tensor], config: ModelConfig) -> None:
    expected = tensor_shapes(config)
    missing = [n for n in expected if n not in tensors]
    if missing:
        raise ModelError(f"{path}: missing tensor {missing[0]!r}")
    unexpected = sorted(set(tensors) - set(expected))
    if unexpected:
        raise ModelError(f"{path}: unexpected tensor {unexpected[0]!r}")
    for name, shape in expected.items():
        t = tensors[name]
        if t.dtype != torch.float32:
            raise ModelError(f"{path}: tensor {name!r} is {t.dtype}, expected float32")
        if tuple(t.shape) != shape:
            raise ModelError(
                f"{path}: tensor {name!r} has shape {list(t.shape)}, expected {list(shape)} "
                f"(from model.json: input_dim {config.input_dim}, hidden_size "
                f"{config.hidden_size}, num_layers {config.num_layers})"
            )
        if not bool(torch.isfinite(t).all()):
            raise ModelError(f"{path}: tensor {name!r} holds NaN or Inf")


def _sniff_weights(path: Path, data: bytes) -> None:
    if data[:4] == b"PK\x03\x04":
        raise ModelError(
            f"{path}: is a zip archive (torch.save output?), not safetensors; refusing to unpickle"
        )
    if data[:1] == b"\x80" and len(data) > 1 and 2 <= data[1] <= 5:
        raise ModelError(f"{path}: is a Python pickle, not safetensors; refusing to unpickle")
    if len(data) < 10:
        raise ModelError(f"{path}: not a safetensors file ({len(data)} bytes)")
    n = int.from_bytes(data[:8], "little")
    if n < 2 or 8 + n > len(data) or data[8:9] != b"{":
        raise ModelError(f"{path}: not a safetensors file (bad header length or header)")


def read_header(folder: str | os.PathLike[str]) -> ModelHeader:
    """Read and check `folder/model.json` alone."""
    folder = Path(folder)
    path = folder / HEADER_FILE
    if not folder.is_dir():
        raise ModelError(f"{folder}: no such model folder")
    if not path.is_file():
        raise ModelError(f"{path}: missing model.json (not a model folder, or export incomplete)")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelError(f"{path}: cannot read JSON ({exc})") from None
    try:
        return ModelHeader.from_json(data)
    except ModelError as exc:
        raise ModelError(f"{path}: {exc}") from None


def load_model(folder: str | os.PathLike[str]) -> LoadedModel:
    """Load a model folder, checking everything (see the module docstring); never unpickles.

    Raises `ModelError` (one line, naming the file) on a missing model.json, an unknown
    format or version, a weights file that is not safetensors (pickle, zip, garbage),
    missing/unexpected tensors, a dtype other than float32, shapes that disagree with
    model.json, or NaN/Inf weights.
    """
    folder = Path(folder)
    header = read_header(folder)
    path = folder / WEIGHTS_FILE
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ModelError(f"{path}: cannot read weights ({exc.strerror or exc})") from None
    _sniff_weights(path, data)
    try:
        tensors = safetensors.torch.load(data)
    except Exception as exc:  # SafetensorError and friends on malformed input
        raise ModelError(f"{path}: not a valid safetensors file ({exc})") from None
    _check_tensors(path, tensors, header.config)
    model = LstmModel(header.config)
    model.load_state_dict(tensors, strict=True)
    model.eval()
    return LoadedModel(path=folder, header=header, model=model)
