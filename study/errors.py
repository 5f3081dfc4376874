"""The study's error types: bad input that the ``study`` command reports as one message and exit 2.

Raise a :class:`StudyError` (or one of its subclasses) for a problem the user
can fix: its message names the thing (a params key, a file) and the fix. The
CLI prints ``study <command>: <message>`` and exits with 2. Anything else that
escapes a command is a bug and keeps its traceback.

The subclasses keep the built-in exception each case used to raise as a
second base, so ``except FileNotFoundError`` / ``except ValueError`` code
still catches them.
"""

from __future__ import annotations


class StudyError(Exception):
    """Bad input: the message names the thing and the fix."""


class MissingInputError(StudyError, FileNotFoundError):
    """A file a command needs is absent (a model, an eval.json, a runs.mcap, a params file)."""


class DamagedInputError(StudyError, ValueError):
    """A file is there but cannot be read: a corrupt zip, JSON, pickle or MCAP."""
