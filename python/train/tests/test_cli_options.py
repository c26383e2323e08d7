"""The CLI's options come from the config dataclasses: same defaults, the field's docstring as
help, and no config module (torch) imported for `--version` or the top-level `--help`."""

from __future__ import annotations

import argparse
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from bilate.cli import build_parser
from bilate.cli_options import Option, add_config_options, config_kwargs, field_docs


@dataclass
class _Demo:
    """A config of every kind of field."""

    name: str
    """Required: no default."""
    rate_hz: float = 2.5
    """A float with a 100 % sign in its help."""
    count: int = 3
    """An int."""
    where: Path | None = None
    """An optional path."""
    items: tuple[str, ...] = ("a", "b")
    """A comma list."""
    quiet: bool = False
    """A switch."""
    every: bool = True
    """Inverted on the command line."""
    workers: int = field(default_factory=lambda: 7)
    """Computed by the dataclass when not given."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser()
    names = ("name", "rate_hz", "count", "where", "items", "quiet", "every", "workers")
    add_config_options(parser, _Demo, names, {"every": Option(flag="--only-one", invert=True)})
    return parser


def _parse(*argv: str) -> _Demo:
    names = ("name", "rate_hz", "count", "where", "items", "quiet", "every", "workers")
    return _Demo(**config_kwargs(_Demo, _parser().parse_args(argv), names))


def test_defaults_types_and_flags_come_from_the_fields() -> None:
    assert _parse("--name", "x") == _Demo(name="x")
    got = _parse(
        "--name=y", "--rate-hz", "4", "--count", "5", "--where", "p", "--items", "c,d",
        "--quiet", "--only-one", "--workers", "2",
    )  # fmt: skip
    assert got == _Demo("y", 4.0, 5, Path("p"), ("c", "d"), True, False, 2)
    with pytest.raises(SystemExit):
        _parser().parse_args(["--count", "5"])  # --name is required


def test_help_is_the_fields_docstring_with_its_default() -> None:
    assert field_docs(_Demo)["workers"] == "Computed by the dataclass when not given."
    text = " ".join(_parser().format_help().split())
    assert "--rate-hz X A float with a 100 % sign in its help. (default: 2.5)" in text
    assert "--items ITEMS A comma list. (default: a,b)" in text
    assert "--only-one Inverted on the command line." in text


@pytest.mark.parametrize(
    ("command", "cls_path", "required"),
    [
        (["train"], "bilate.train_config:TrainConfig", ["--method", "sm-4ch"]),
        (["eval"], "bilate.evaluate:EvalConfig", ["--model", "m", "--out", "o"]),
        (["collect"], "bilate.collect:CollectConfig", ["--method", "4ch", "--out", "o"]),
        (["policy", "serve"], "bilate.serve:ServeConfig", ["--model", "m"]),
    ],
)
def test_every_subcommand_default_is_its_configs(
    command: list[str], cls_path: str, required: list[str]
) -> None:
    import importlib

    module, name = cls_path.split(":")
    cls = getattr(importlib.import_module(module), name)
    extra = ["--data", "d", "--out", "o"] if command == ["train"] else []
    args = build_parser().parse_args([*command, *required, *extra])
    docs = field_docs(cls)
    for f in cls.__dataclass_fields__.values():
        if hasattr(args, f.name) and f.name not in ("method", "model", "out"):
            assert getattr(args, f.name) == f.default, (command, f.name)
            assert docs[f.name], (cls, f.name)


def test_version_and_top_level_help_import_no_config_module() -> None:
    code = (
        "import sys, contextlib, io\n"
        "from bilate.cli import main\n"
        "for argv in (['--version'], ['--help']):\n"
        "    with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
        "        main(argv)\n"
        "print(sorted(m for m in sys.modules if m == 'torch' or m.startswith('bilate.')))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert done.stdout.split() == [
        "['bilate.cli',",
        "'bilate.cli_commands',",
        "'bilate.cli_options']",
    ]
