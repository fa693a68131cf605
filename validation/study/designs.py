"""The samples of a study's design, and the Morris and Sobol analyses of its results.

Latin hypercube, Morris and Sobol (Saltelli) samples and the Morris and Sobol indices come from
SALib; the one-at-a-time and full-factorial designs are plain grids over each parameter's range
(docs/studies.md, "Designs").
"""

from __future__ import annotations

import warnings

import numpy as np

from validation.study.spec import Study


def sample_count(study: Study) -> int:
    """How many samples the design has (k parameters): oat 1 + k levels, grid levels^k, lhs N,
    morris N (k + 1), sobol N (k + 2) (first and total order, no second order)."""
    k = len(study.parameters)
    return {"oat": 1 + k * (study.levels or 0), "grid": (study.levels or 0) ** k, "lhs": study.samples or 0,
            "morris": (study.samples or 0) * (k + 1), "sobol": (study.samples or 0) * (k + 2)}[study.design]


def design_samples(study: Study) -> np.ndarray:
    """The parameter values of every sample, shape (n, k), columns in ``study.paths`` order (SI).

    oat: row 0 is the base case, then for each parameter its ``levels`` values evenly over its
    range, the others at their base values. grid: every combination of those levels, the last
    parameter varying fastest. lhs, morris, sobol: SALib's samplers with ``study.seed`` (the
    distributions applied by SALib from uniform variates).
    """
    ps = study.parameters
    base = np.array([p.base for p in ps])
    if study.design == "oat":
        rows = [base]
        for i, p in enumerate(ps):
            for v in np.linspace(p.lower, p.upper, study.levels):
                row = base.copy()
                row[i] = v
                rows.append(row)
        return np.array(rows)
    if study.design == "grid":
        axes = [np.linspace(p.lower, p.upper, study.levels) for p in ps]
        return np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    problem = study.salib_problem()
    with warnings.catch_warnings():  # SALib warns of what the reader already checked (powers of 2)
        warnings.simplefilter("ignore")
        if study.design == "lhs":
            from SALib.sample import latin

            x = latin.sample(problem, study.samples, seed=study.seed)
        elif study.design == "morris":
            from SALib.sample import morris

            x = morris.sample(problem, study.samples, num_levels=study.levels, seed=study.seed)
        else:
            from SALib.sample import sobol

            x = sobol.sample(problem, study.samples, calc_second_order=False, seed=study.seed)
    return np.asarray(x, dtype=float)


def morris_indices(study: Study, x: np.ndarray, y: np.ndarray) -> dict:
    """Morris elementary effects (docs/studies.md, eq. P1) of ``y`` (V_cr, m/s) over the samples ``x``.

    Returns
    -------
    dict of str to list
        ``names``, ``mu``, ``mu_star``, ``sigma``, ``mu_star_conf`` (m/s, per parameter; the
        confidence interval of mu* at 95 % by SALib's bootstrap).
    """
    from SALib.analyze import morris

    r = morris.analyze(study.salib_problem(), x, y, num_levels=study.levels, seed=study.seed, print_to_console=False)
    keys = ("mu", "mu_star", "sigma", "mu_star_conf")
    return {"names": list(r["names"]), **{k: [float(v) for v in r[k]] for k in keys}}


def sobol_indices(study: Study, y: np.ndarray) -> dict:
    """First-order and total Sobol indices (docs/studies.md, eq. P2) of ``y`` (V_cr) over the Saltelli
    samples, by SALib.

    Returns
    -------
    dict of str to list
        ``names``, ``S1``, ``S1_conf``, ``ST``, ``ST_conf`` (the 95 % confidence half-widths of
        SALib's bootstrap).
    """
    from SALib.analyze import sobol

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = sobol.analyze(study.salib_problem(), y, calc_second_order=False, seed=study.seed, print_to_console=False)
    return {"names": study.paths, **{k: [float(v) for v in r[k]] for k in ("S1", "S1_conf", "ST", "ST_conf")}}


__all__ = ["design_samples", "morris_indices", "sample_count", "sobol_indices"]
