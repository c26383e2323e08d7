"""bilate: imitation learning based on bilateral control (Python side)."""

__version__ = "0.1.0"
