"""The paper-reproduction table behind ``idsice reproduce``.

Each model module contributes rows through a ``reproduction_rows()`` function listed in
``SECTIONS``; this module only collects them.
"""

from __future__ import annotations

import importlib
from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class ReproRow:
    """One row: our value of a quantity set against the paper's.

    paper is a number, a short text (e.g. "< 3 h") or None when the paper gives none.
    """

    key: str
    quantity: str
    paper: float | str | None
    ours: float | None
    unit: str
    source: str

    def as_dict(self) -> dict:
        return asdict(self)


#: "module:function" entries, each returning a list of ReproRow. Order is the table's order.
SECTIONS = [
    "idsice_core.environment:reproduction_rows",
    "idsice_core.authority:reproduction_rows",
    "idsice_core.frame:reproduction_rows",
    "idsice_core.attitude:reproduction_rows",
    "idsice_core.orbit:reproduction_rows",
]


def reproduction_rows() -> list[ReproRow]:
    """All rows of the reproduction table, computed now."""
    rows: list[ReproRow] = []
    for entry in SECTIONS:
        module, func = entry.split(":")
        rows.extend(getattr(importlib.import_module(module), func)())
    return rows
