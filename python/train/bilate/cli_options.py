"""Command-line options generated from the config dataclasses: one declaration per option.

A config field `batch_size: int = 100` with its docstring becomes `--batch-size N` of type
int, default 100 (the field's default, read from the dataclass), whose help is the field's
docstring. `add_config_options` adds the options of the fields named; `config_kwargs` reads
them back as keyword arguments for the dataclass. What the CLI adds beyond a field — choices,
a metavar, a positional or inverted flag — is passed per field as an `Option`; a flag with no
config field at all is an ordinary `add_argument` in `bilate.cli_commands`.

Typing: `int`, `float`, `str`, `Path` become the option's `type`; `X | None` is `X` with
default None; `tuple[str, ...]` is a comma-separated list; a `bool` field defaulting to False
is a `store_true` flag (one defaulting to True needs an `Option` with `flag` and
`invert=True`, e.g. `--phase0-only` for `all_phases`). A field without a default is required;
one with a `default_factory` defaults to None on the command line, which `config_kwargs`
leaves out so that the dataclass computes it.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import textwrap
import types
import typing
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

_UNSET: Any = object()


@dataclass(frozen=True)
class Option:
    """What the command line adds to one config field (everything else comes from the field)."""

    choices: Sequence[Any] | None = None
    """The values argparse accepts (the config's own constant, e.g. `METHODS`)."""
    metavar: str | None = None
    """The placeholder in usage and help; None: derived from the type (N, X, DIR, ...)."""
    help: str | None = None
    """Help text in place of the field's docstring (None: the docstring)."""
    flag: str | None = None
    """The option string in place of `--kebab-name`; without a leading `-`: a positional."""
    invert: bool = False
    """A bool field set to the opposite of its default by `flag` (store_false for True)."""
    type: Callable[[str], Any] | None = None
    """Parses the string in place of the field's type (e.g. a keyword besides a list)."""
    default: Any = _UNSET
    """The command line's default in place of the field's; None: left to the dataclass."""


def field_docs(cls: type) -> dict[str, str]:
    """The docstring under each field of the dataclass `cls` (attribute docstrings), one line."""
    try:
        source = textwrap.dedent(inspect.getsource(cls))
    except (OSError, TypeError):
        return {}
    body = ast.parse(source).body[0]
    assert isinstance(body, ast.ClassDef)
    docs: dict[str, str] = {}
    for stmt, after in zip(body.body, body.body[1:], strict=False):
        if (
            isinstance(stmt, ast.AnnAssign)
            and isinstance(stmt.target, ast.Name)
            and isinstance(after, ast.Expr)
            and isinstance(after.value, ast.Constant)
            and isinstance(after.value.value, str)
        ):
            docs[stmt.target.id] = " ".join(after.value.value.split())
    return docs


def _comma_list(text: str) -> tuple[str, ...]:
    return tuple(item for item in text.split(",") if item)


def _base_type(hint: Any) -> Any:
    """The type behind `hint` (`X` of `X | None`)."""
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return hint


def _parser_of(hint: Any) -> Callable[[str], Any]:
    if hint in (int, float, str, Path):
        return hint
    if typing.get_origin(hint) is tuple:
        return _comma_list
    raise TypeError(f"no command-line type for {hint!r}")


_METAVARS = {int: "N", float: "X", Path: "DIR"}


def _default_text(value: Any) -> str:
    if isinstance(value, tuple):
        return ",".join(map(str, value))
    return str(value)


def add_config_options(
    parser: argparse.ArgumentParser,
    cls: type,
    names: Sequence[str],
    options: dict[str, Option] | None = None,
) -> None:
    """Adds one argparse option per field of `cls` in `names`, in that order (module docstring)."""
    options = options or {}
    unknown = set(options) - set(names)
    if unknown:
        raise ValueError(f"options for fields not added: {sorted(unknown)}")
    hints = typing.get_type_hints(cls)
    docs = field_docs(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for name in names:
        field, opt = fields[name], options.get(name, Option())
        base = _base_type(hints[name])
        has_default = field.default is not dataclasses.MISSING
        default = field.default if has_default else None
        if opt.default is not _UNSET:
            default = opt.default
        required = not has_default and field.default_factory is dataclasses.MISSING
        help_text = opt.help if opt.help is not None else docs.get(name, "")
        flag = opt.flag or "--" + name.replace("_", "-")
        kwargs: dict[str, Any] = {}
        if base is bool:
            if default is True and not opt.invert:
                raise ValueError(f"{cls.__name__}.{name}: a True bool needs an inverted flag")
            kwargs["action"] = "store_false" if opt.invert else "store_true"
        else:
            kwargs["type"] = opt.type or _parser_of(base)
            kwargs["metavar"] = opt.metavar or _METAVARS.get(base)
            if opt.choices is not None:
                kwargs["choices"] = list(opt.choices)
                kwargs["metavar"] = opt.metavar
            if default not in (None, "") and not required:
                help_text += f" (default: {_default_text(default)})"
        if not flag.startswith("-"):
            parser.add_argument(flag, help=help_text.replace("%", "%%"), **kwargs)
            continue
        if base is not bool:
            kwargs["default"] = default
            kwargs["required"] = required
        parser.add_argument(flag, dest=name, help=help_text.replace("%", "%%"), **kwargs)


def config_kwargs(cls: type, args: argparse.Namespace, names: Sequence[str]) -> dict[str, Any]:
    """The keyword arguments of `cls` for the fields in `names`, from parsed `args`; a None left
    by the command line is left out where the field has a default of its own."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    out: dict[str, Any] = {}
    for name in names:
        value = getattr(args, name)
        field = fields[name]
        has_own = (
            field.default is not dataclasses.MISSING
            or field.default_factory is not dataclasses.MISSING
        )
        if value is None and has_own:
            continue
        out[name] = value
    return out


def field_default(cls: type, name: str) -> Any:
    """The default of field `name` of `cls` (a `default_factory` called)."""
    field = {f.name: f for f in dataclasses.fields(cls)}[name]
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    raise ValueError(f"{cls.__name__}.{name} has no default")
