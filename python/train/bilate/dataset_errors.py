"""Errors of the demonstration dataset (`bilate.dataset`): one class per kind of bad input,
each a `DatasetError` whose message is one line and names the file."""

from __future__ import annotations


class DatasetError(Exception):
    """Any problem loading a dataset; the message is one line and names the file."""

    def __init__(self, message: str) -> None:
        super().__init__(_one_line(message))


class DatasetConfigError(DatasetError, ValueError):
    """An invalid `DatasetConfig` (unknown method, bad period, ...)."""


class EmptyFolderError(DatasetError):
    """The folder is missing or holds no `*.mcap` file."""


class CorruptFileError(DatasetError):
    """A file that cannot be read or is not a valid (complete) MCAP file."""


class MissingChannelError(DatasetError):
    """A required channel is absent or has no messages."""


class BadRecordError(DatasetError):
    """A message that does not follow the recording spec (schema, joints, non-finite, times)."""


class LengthMismatchError(DatasetError):
    """Slave and master channels differ in sample count or sample times."""


def _one_line(text: str) -> str:
    return " ".join(str(text).split())
