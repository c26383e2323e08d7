"""The repository this package sits in: the one home of the root lookup, for the data
folders beside the code (`scenarios/`, `protocols/`) and the Rust build (`target/`).

The package lives at `python/train/bilate/` of the repository (an editable install, as
`make venv` makes), so the root is three folders above this file's folder.
"""

from __future__ import annotations

from pathlib import Path


def repo_root() -> Path:
    """The repository's root folder (the one holding `Cargo.toml` and `scenarios/`)."""
    return Path(__file__).resolve().parents[3]
