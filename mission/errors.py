"""Typed errors of the planning core. CLIs turn them into one line per problem and an exit status."""

from __future__ import annotations

from collections.abc import Sequence


class MissionError(Exception):
    """Base class of every error the mission package raises on bad input."""


class MapError(MissionError):
    """A room map file is unreadable or invalid.

    ``str(err)`` is a single line naming the file, the key path and the offending value, e.g.
    ``config/rooms/x.yaml: obstacles[sofa].height: must be > 0 (got -0.2)``. Numbers print as plain
    numbers (``0.85``, never ``np.float64(0.85)``).
    """

    def __init__(self, file: str, key: str, message: str, value: object = None, *, has_value: bool = True):
        self.file = file
        self.key = key
        self.message = message
        self.value = value
        text = f"{file}: {key}: {message}" if key else f"{file}: {message}"
        if has_value:
            text += f" (got {_short(value)})"
        self.line = text
        super().__init__(text)

    @property
    def problems(self) -> tuple[MapError, ...]:
        """Every problem this error stands for (one here; :class:`MapErrors` carries several)."""
        return (self,)


class MapErrors(MapError):
    """Several problems of one map, found in one pass. A :class:`MapError` (its file, key, message and
    value are the first problem's), so callers that catch ``MapError`` keep working; ``str()`` is one line
    per problem, in the order they were found, and ``problems`` holds them all."""

    def __init__(self, problems: Sequence[MapError]):
        if not problems:
            raise ValueError("MapErrors needs at least one problem")
        first = problems[0]
        super().__init__(first.file, first.key, first.message, first.value, has_value=False)
        self._problems = tuple(p for err in problems for p in err.problems)
        self.line = first.line
        self.args = ("\n".join(p.line for p in self._problems),)

    def __str__(self) -> str:
        return str(self.args[0])

    @property
    def problems(self) -> tuple[MapError, ...]:
        return self._problems


def raise_all(problems: Sequence[MapError]) -> None:
    """Raise nothing for no problems, the problem itself for one, :class:`MapErrors` for several."""
    if len(problems) == 1:
        raise problems[0]
    if problems:
        raise MapErrors(problems)


class PlanningInputError(MissionError):
    """A planning request is invalid (unknown place, bad coordinates, bad option)."""


def plain(value: object) -> object:
    """``value`` with numpy scalars and arrays (also inside lists, tuples and dicts) turned into plain Python
    numbers and lists, so that ``repr`` prints ``0.85``, not ``np.float64(0.85)``."""
    if isinstance(value, bool | str | None):
        return value
    if hasattr(value, "tolist") and callable(value.tolist):  # numpy scalar or array
        return plain(value.tolist())
    if isinstance(value, float):
        return round(value, 6) if abs(value) < 1e15 else value
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {plain(k): plain(v) for k, v in value.items()}
    return value


def _short(value: object, limit: int = 60) -> str:
    text = repr(plain(value))
    return text if len(text) <= limit else text[: limit - 3] + "..."
