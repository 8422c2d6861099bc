"""The package's exceptions."""

from __future__ import annotations


class ScenarioError(ValueError):
    """A scenario or model file was rejected.

    ``str(e)`` is the text ``shoal validate`` prints, one problem per line;
    ``e.problems`` lists them as dicts with ``file``, ``key`` (the dotted key path,
    empty for the whole file), ``line`` and ``column`` (1-based, or None where the
    parser gives none) and ``reason``.
    """

    def __init__(self, message: str, problems: "list[dict] | None" = None):
        super().__init__(message, problems or [])
        self.problems = problems or []

    def __str__(self) -> str:
        return self.args[0]
