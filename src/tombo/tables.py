"""A config table -> its section's dataclass: the one builder that ``tombo.config`` (every
section) and ``tombo.tasks`` (``[task]``, for ``tombo.variation``) share. A leaf module: it
imports nothing of tombo, so neither of them imports the other."""

from __future__ import annotations

import dataclasses
from typing import Any


def to_dataclass(cls: type, values: dict[str, Any]):
    """``cls`` from the keys of ``values`` that are its fields (lists as tuples; the other
    keys, such as ``[task]``'s of the other tasks, are left out)."""
    fields = {f.name for f in dataclasses.fields(cls)}
    return cls(**{k: tuple(v) if isinstance(v, list) else v
                  for k, v in values.items() if k in fields})
