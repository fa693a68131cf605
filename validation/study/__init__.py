"""Parameter studies of a case: designs from SALib, run on Dask distributed into a resumable Parquet
dataset, and their report (``railhunt study``; docs/studies.md).

    >>> from validation.study import ParameterStudy
    >>> study = ParameterStudy("uneven_wear_car", folder="uneven_wear_car.study")
    >>> frame = study.run(workers=2)          # one row per sample: parameters, results, status
    >>> study.report("report/")               # figures, SUMMARY.md, summary.json
"""

from __future__ import annotations

from pathlib import Path
from typing import TextIO

import importlib

#: Exported names and their modules, imported on first use (``railhunt --help`` need not load them).
_LAZY = {"StudyFolder": "engine", "StudyRun": "engine", "run_study": "engine", "Study": "spec",
         "StudyError": "spec", "StudyParameter": "spec", "builtin_study_names": "spec", "read_study": "spec"}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f"validation.study.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'validation.study' has no attribute {name!r}")


class ParameterStudy:
    """A study file bound to its folder: run it (resuming), read its results, write its report.

    Parameters
    ----------
    study : str, Path or Study
        A study file, a built-in study name, or a read :class:`Study`.
    folder : path, optional
        The study folder (default ``./<name>.study``).
    nonlinear : bool
        Also each sample's nonlinear critical speed (``--nonlinear``; a file's ``compute =
        "nonlinear"`` does it without).
    """

    def __init__(self, study, folder: str | Path | None = None, nonlinear: bool = False):
        from validation.study.engine import default_folder
        from validation.study.spec import Study, read_study, with_nonlinear

        self.study = study if isinstance(study, Study) else read_study(study)
        if nonlinear:
            self.study = with_nonlinear(self.study)
        self.folder = Path(default_folder(self.study) if folder is None else folder)
        self.last_run = None

    def run(self, *, scheduler: str | None = None, workers: int | None = None, new: bool = False,
            stream: TextIO | None = None):
        """Run what the folder does not hold yet; the whole dataset as a pandas DataFrame
        (:attr:`last_run`: the :class:`validation.study.engine.StudyRun`)."""
        from validation.study.engine import run_study

        self.last_run = run_study(self.study, self.folder, scheduler=scheduler, workers=workers, new=new,
                                  stream=stream)
        return self.last_run.frame

    def results(self):
        """The rows in the folder (one per finished sample), without running anything."""
        from validation.study.engine import StudyFolder

        return StudyFolder(self.folder).read_results(self.study.paths)

    def report(self, out: str | Path, **options):
        """Write the report of the results so far into ``out`` (figures, SUMMARY.md, summary.json,
        study.html); its summary (a dict). ``options``: those of
        :func:`validation.study.report.write_report` (``proposals``, ``n_apply``, ``page``, ``progress``)."""
        from validation.study.report import write_report

        return write_report(self.study, self.results(), Path(out), folder=self.folder, **options)

    def proposals(self, n_apply: int | None = None, progress=None):
        """The design proposals at the base case (:func:`validation.study.proposals.design_proposals`)."""
        from validation.study.proposals import N_APPLY, design_proposals

        return design_proposals(self.study, N_APPLY if n_apply is None else n_apply, progress=progress)


__all__ = ["ParameterStudy", "Study", "StudyError", "StudyFolder", "StudyParameter", "StudyRun",
           "builtin_study_names", "read_study", "run_study"]
