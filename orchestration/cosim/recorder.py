"""Record chosen outputs at chosen macro steps, streaming them instead of hoarding them."""

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Recorder:
    """Record ``variables`` ("component.variable") every ``every`` macro steps.

    Each sample goes to ``sink(t, values)`` if given; it is kept in memory only if
    ``keep`` is true.  With the macro step T_m / m and ``every = m`` the samples are the
    stroboscopic Poincaré section, taken at exactly the section times.
    """

    variables: list
    every: int = 1
    sink: Callable | None = None
    keep: bool = True
    _t: list = field(default_factory=list, repr=False)
    _rows: list = field(default_factory=list, repr=False)

    def __post_init__(self):
        if self.every < 1:
            raise ValueError(f"Recorder.every must be >= 1 (got {self.every})")
        for name in self.variables:
            if name.count(".") < 1:
                raise ValueError(f"recorded variable {name!r} must be 'component.variable'")

    def reset(self) -> None:
        self._t.clear()
        self._rows.clear()

    def record(self, t: float, values: list) -> None:
        if self.sink is not None:
            self.sink(t, values)
        if self.keep:
            self._t.append(t)
            self._rows.append(values)

    def arrays(self):
        """(time, {variable: values}) of what was kept."""
        rows = np.array(self._rows, dtype=float).reshape(len(self._rows), len(self.variables))
        return np.array(self._t), {name: rows[:, i] for i, name in enumerate(self.variables)}
