"""The tables of a case file as written, kept on every case the reader builds.

:class:`CaseDocument` is plain data (the parsed TOML tables and the folder relative paths
are read from), so that :mod:`railcore.parameters` can hold it without importing the
reader; :mod:`railcore.case_file` builds it, resolves parameter paths against its schema
(:func:`~railcore.case_file.get_parameter`, :func:`~railcore.case_file.with_parameters`)
and reads changed copies again.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any


def plain_tables(data: Any) -> Any:
    """A deep copy of a TOML document with every table a plain dict."""
    if isinstance(data, Mapping):
        return {str(k): plain_tables(v) for k, v in data.items()}
    return copy.deepcopy(data)


@dataclass(frozen=True, eq=False)
class CaseDocument:
    """The tables of a case as written (before defaults and derived values), and its folder.

    Attributes
    ----------
    tables : dict
        The parsed TOML document, nested dicts (a private copy: read it with
        :meth:`to_dict`, change it with :func:`railcore.case_file.with_parameters`).
    base_dir : str
        Folder that relative paths in [profiles] are read from.
    """

    tables: dict
    base_dir: str

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], base_dir: str | Path) -> "CaseDocument":
        """A private deep copy of ``data`` (nested mappings become dicts)."""
        return cls(plain_tables(data), str(base_dir))

    def to_dict(self) -> dict:
        """A deep copy of the tables, free to modify."""
        return plain_tables(self.tables)

    def with_value(self, path: tuple[str, ...], value: Any) -> "CaseDocument":
        """A copy with the key at ``path`` (table names, then the key) set to ``value``.

        Missing tables on the way are created; ``value=None`` removes the key (TOML has no
        null: the key is then not given, as if left out of the file). The path is not
        checked here (:func:`railcore.case_file.with_parameters` checks it against the schema).
        """
        # only the tables on the way are copied, the others shared: a document is never changed in
        # place (readers copy it, to_dict copies it), and a study sets some thirty keys per sample
        tables = dict(self.tables)
        node = tables
        for name in path[:-1]:
            child = node.get(name)
            node[name] = child = {} if child is None else (dict(child) if isinstance(child, Mapping) else child)
            node = child
        if value is None:
            node.pop(path[-1], None)
        else:
            node[path[-1]] = value
        return CaseDocument(tables, self.base_dir)


__all__ = ["CaseDocument", "plain_tables"]
