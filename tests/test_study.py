"""railhunt study: the study-file reader's errors, each design's samples, the SALib analyses'
wiring on closed forms, and (test_study_dask.py) execution, resume and the report.

Base case: the textbook suspended wheelset (about 0.1 s a critical speed), tiny designs.
"""

import json
import textwrap

import numpy as np
import pytest

from validation.study.designs import design_samples, morris_indices, sample_count, sobol_indices
from validation.study.spec import StudyError, read_study
from vehicle_cases import CONE_CAR

WHEELSET = "suspended_wheelset_textbook"


def study_file(tmp_path, body: str, name: str = "s.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(body))
    return p


def write_toml(path, data: dict) -> None:
    """A case mapping as a TOML file (tables of numbers and strings, nested tables)."""
    def table(prefix, node, out):
        plain = {k: v for k, v in node.items() if not isinstance(v, dict)}
        if prefix:
            out.append(f"[{prefix}]")
        out += [f"{k} = {json.dumps(v)}" for k, v in plain.items()]
        for k, v in node.items():
            if isinstance(v, dict):
                table(f"{prefix}.{k}" if prefix else k, v, out)
    lines: list[str] = []
    table("", data, lines)
    path.write_text("\n".join(lines) + "\n")


def two_parameter_study(tmp_path, design: str, extra: str = "", params: str | None = None):
    params = params or '''
        "wheelset.gamma" = { range = ["-30%", "+10%"] }
        "primary.k_x_p" = { range = [4e5, 6e5] }
        '''
    return read_study(study_file(tmp_path, f'''
        [study]
        name = "t"
        case = "{WHEELSET}"
        design = "{design}"
        {extra}
        [parameters]
        {params}
        '''))


# ----------------------------------------------------------------------------------------- reader
H = '[study]\ncase="suspended_wheelset_textbook"\n'
BAD = [
    ('[study]\nname="t"\ncase="suspended_wheelset_textbook"\ndesign="lhs"\nsamples=4\nsed=1\n'
     '[parameters]\n"wheelset.gamma"={range=["-1%","+1%"]}', "study.sed", "unknown key"),
    (H + 'design="random"\n[parameters]\n"wheelset.gamma"={range=["-1%","+1%"]}',
     "study.design", "expected one of 'oat', 'grid', 'lhs', 'morris', 'sobol'"),
    (H + 'design="lhs"\n[parameters]\n"wheelset.gamma"={range=["-1%","+1%"]}',
     "study.samples", "missing"),
    (H + 'design="sobol"\nsamples=6\n[parameters]\n"wheelset.gamma"={range=["-1%","+1%"]}',
     "study.samples", "power of 2"),
    (H + 'design="morris"\nsamples=4\nlevels=3\n'
     '[parameters]\n"wheelset.gamma"={range=["-1%","+1%"]}', "study.levels", "even"),
    ('[study]\ncase="no_such_case"\ndesign="oat"\n[parameters]\n"wheelset.gamma"={range=["-1%","+1%"]}',
     "study.case", "built-in cases"),
    (H + 'design="oat"\n[parameters]\n"wheelset.gama"={range=["-1%","+1%"]}',
     "parameters.'wheelset.gama'", "did you mean wheelset.gamma"),
    (H + 'design="oat"\n[parameters]\n"wheelset.gamma"={range=["-30","+10%"]}',
     "parameters.'wheelset.gamma'.range", "expected a number (SI) or 'X%'"),
    (H + 'design="oat"\n[parameters]\n"wheelset.gamma"={range=["+10%","-30%"]}',
     "parameters.'wheelset.gamma'.range", "expected lower < upper"),
    (H + 'design="oat"\n[parameters]\n"wheelset.gamma"={range=["-30%","+2000%"]}',
     "parameters.'wheelset.gamma'.range", "0 < value < 0.5"),
    (H + 'design="oat"\n[parameters]\n'
     '"wheelset.gamma"={distribution="normal",mean="+0%",sd="5%"}', "parameters", "needs a range for every parameter"),
    (H + 'design="lhs"\nsamples=4\n[parameters]\n'
     '"wheelset.gamma"={distribution="truncnorm",range=["-10%","+10%"],mean="+0%"}', "parameters.'wheelset.gamma'.sd",
     "needs mean and sd"),
    (H + 'design="lhs"\nsamples=4\n[parameters]\n'
     '"wheelset.gamma"={distribution="normal",range=["-10%","+10%"],mean="+0%",sd="1%"}',
     "parameters.'wheelset.gamma'.range", "truncnorm"),
    (H + 'design="oat"\n[parameters]\n"wheelset.gamma"={range=["-1%","+1%"],step=2}',
     "parameters.'wheelset.gamma'.step", "unknown key"),
    (H + 'design="oat"\n[parameters]\nwheelset.gamma={range=["-1%","+1%"]}',
     "parameters.wheelset", "quote the parameter path"),
    (H + 'design="oat"\n[parameters]\n"case.kinematics"={range=[0.0, 1.0]}',
     "parameters.'case.kinematics'", "not a number"),
    (H + 'design="oat"\n[parameters]\n"primary.k_*_q"={range=["-1%","+1%"]}',
     "parameters.'primary.k_*_q'", "matches"),
    (H + 'design="oat"\ndesign_speed=500.0\n[parameters]\n'
     '"wheelset.gamma"={range=["-1%","+1%"]}', "study.design_speed", "within the speed range"),
    (H + 'design="oat"\n[speed]\nV_min=-1.0\n[parameters]\n'
     '"wheelset.gamma"={range=["-1%","+1%"]}', "speed.V_min", "0 < value (m/s)"),
    (H + 'design="grid"\nlevels=100\n[parameters]\n'
     '"primary.k_*_p"={range=[1e5, 2e5]}', "study.levels", "full-factorial"),
    (H + 'design="oat"\n[parameters]\n"primary.k_*_p"={range=["-1%","+1%"]}',
     "parameters.'primary.k_*_p'.range", "primary.k_z_p: got '-1%', relative to a base value of 0"),
    ('[stduy]\n', "stduy", "unknown table"),
    ('[study\n', "", "not a valid TOML file"),
]


@pytest.mark.parametrize("text, key, words", BAD, ids=[b[1] + ":" + b[2][:20] for b in BAD])
def test_reader_errors_name_the_file_the_key_and_what_is_allowed(tmp_path, text, key, words):
    path = study_file(tmp_path, text)
    with pytest.raises(StudyError) as info:
        read_study(path)
    message = str(info.value)
    assert message.startswith(f"{path}: {key}" if key else f"{path}:"), message
    assert words in message, message


def test_reader_resolves_relative_values_wildcards_and_the_builtin_study(tmp_path):
    s = two_parameter_study(tmp_path, "oat", "levels = 3", '''
        "wheelset.gamma" = { range = ["-30%", "+10%"] }
        "primary.k_x_p" = { distribution = "truncnorm", range = ["-20 %", "+20%"], mean = "+0%", sd = "10%" }
        "primary.k_y_?" = { range = ["-20 %", "+20%"] }
        ''')
    g, kx, ky = s.parameters
    assert (g.path, kx.path, ky.path) == ("wheelset.gamma", "primary.k_x_p", "primary.k_y_p")
    assert g.lower == pytest.approx(0.7 * g.base, rel=1e-15) and g.upper == pytest.approx(1.1 * g.base, rel=1e-15)
    assert kx.sd == pytest.approx(0.1 * kx.base, rel=1e-15) and kx.mean == kx.base
    # the built-in study's parameter table on the conical car (same topology as manchester_car,
    # no contact tables to build): 32 distinct component paths, every range end accepted
    from importlib import resources

    text = (resources.files("railcore.studies") / "uneven_wear_car.toml").read_text()
    assert 'case = "manchester_car"' in text
    write_toml(tmp_path / "cone_car.toml", CONE_CAR)
    car = read_study(study_file(tmp_path, text.replace('case = "manchester_car"', 'case = "cone_car.toml"')))
    assert len(car.parameters) == 32 and len(set(car.paths)) == 32 and car.design == "sobol"
    # '*' stands within a name: each wheelset's primary table, not also its sides'
    assert [p for p in car.paths if p.startswith("primary.") and p.endswith("k_x_p")] == \
        [f"primary.w{i}.k_x_p" for i in (1, 2, 3, 4)]
    # a changed study file is a new digest (what binds a folder to its study)
    other = two_parameter_study(tmp_path, "oat", "levels = 4")
    assert other.digest != s.digest


# ----------------------------------------------------------------------------------------- designs
def in_range(s, x):
    lo = np.array([p.lower for p in s.parameters])
    hi = np.array([p.upper for p in s.parameters])
    return np.all(x >= lo - 1e-12 * np.abs(lo)) and np.all(x <= hi + 1e-12 * np.abs(hi))


def test_oat_and_grid_designs(tmp_path):
    s = two_parameter_study(tmp_path, "oat", "levels = 4")
    x = design_samples(s)
    base = np.array([p.base for p in s.parameters])
    assert x.shape == (sample_count(s), 2) == (1 + 2 * 4, 2)
    assert np.array_equal(x[0], base)
    for i, p in enumerate(s.parameters):  # each block: one parameter over its range, the other at base
        block = x[1 + 4 * i: 1 + 4 * (i + 1)]
        np.testing.assert_allclose(block[:, i], np.linspace(p.lower, p.upper, 4), rtol=1e-15)
        assert np.all(block[:, 1 - i] == base[1 - i])
    g = two_parameter_study(tmp_path, "grid", "levels = 3")
    x = design_samples(g)
    assert x.shape == (sample_count(g), 2) == (9, 2)
    levels = [np.linspace(p.lower, p.upper, 3) for p in g.parameters]
    assert {tuple(r) for r in x} == {(a, b) for a in levels[0] for b in levels[1]}


def test_lhs_design_is_salibs_latin_hypercube(tmp_path):
    s = two_parameter_study(tmp_path, "lhs", "samples = 50\nseed = 7")
    x = design_samples(s)
    assert x.shape == (50, 2) and in_range(s, x)
    for i, p in enumerate(s.parameters):  # one sample in each of the 50 strata of each parameter
        strata = np.floor((x[:, i] - p.lower) / (p.upper - p.lower) * 50).astype(int)
        assert sorted(strata) == list(range(50))
    assert np.array_equal(x, design_samples(s))  # the seed makes it reproducible (resume needs it)


def test_lhs_with_distributions(tmp_path):
    s = two_parameter_study(tmp_path, "lhs", "samples = 400\nseed = 1", '''
        "wheelset.gamma" = { distribution = "normal", mean = 0.05, sd = 0.002 }
        "primary.k_x_p" = { distribution = "truncnorm", range = [4.5e5, 5.5e5], mean = 5.2e5, sd = 1e5 }
        ''')
    x = design_samples(s)
    # a Latin hypercube of a normal: its sample moments are much closer than random sampling's
    # (sd/sqrt(400) = 1e-4 for the mean); 3e-5 and 2 % are 3x and 2x what 20 seeds gave at most
    assert abs(x[:, 0].mean() - 0.05) < 3e-5 and x[:, 0].std() == pytest.approx(0.002, rel=0.02)
    assert x[:, 1].min() >= 4.5e5 and x[:, 1].max() <= 5.5e5
    from scipy.stats import truncnorm

    a, b = (4.5e5 - 5.2e5) / 1e5, (5.5e5 - 5.2e5) / 1e5
    assert x[:, 1].mean() == pytest.approx(truncnorm.mean(a, b, loc=5.2e5, scale=1e5), rel=1e-3)


def test_morris_design_moves_one_parameter_per_step_on_the_grid(tmp_path):
    s = two_parameter_study(tmp_path, "morris", "samples = 6\nlevels = 4\nseed = 2", '''
        "wheelset.gamma" = { range = [0.04, 0.06] }
        "primary.k_x_p" = { range = [4e5, 6e5] }
        "primary.k_y_p" = { range = [4e5, 6e5] }
        ''')
    x = design_samples(s)
    k = 3
    assert x.shape == (sample_count(s), k) == (6 * (k + 1), k) and in_range(s, x)
    for t in range(6):
        steps = np.diff(x[t * (k + 1):(t + 1) * (k + 1)], axis=0)
        assert np.all((np.abs(steps) > 0).sum(axis=1) == 1)  # one parameter per step
        assert sorted(np.argmax(np.abs(steps) > 0, axis=1)) == [0, 1, 2]  # each once per trajectory
    unit = (x - [p.lower for p in s.parameters]) / [p.upper - p.lower for p in s.parameters]
    np.testing.assert_allclose(unit * 3, np.round(unit * 3), atol=1e-12)  # on the 4-level grid


def test_sobol_design_is_saltellis(tmp_path):
    s = two_parameter_study(tmp_path, "sobol", "samples = 16\nseed = 3")
    x = design_samples(s)
    assert x.shape == (sample_count(s), 2) == (16 * (2 + 2), 2) and in_range(s, x)
    a, b = x[0::4], x[3::4]  # Saltelli's blocks per base sample: A, AB_1, AB_2, B
    np.testing.assert_array_equal(x[1::4], np.column_stack([b[:, 0], a[:, 1]]))
    np.testing.assert_array_equal(x[2::4], np.column_stack([a[:, 0], b[:, 1]]))


# ------------------------------------------------------------------ the analyses' wiring, closed forms
def test_sobol_indices_of_a_linear_function(tmp_path):
    """Y = sum a_i x_i, x_i uniform on [lo_i, hi_i]: S1_i = ST_i = a_i^2 w_i^2 / sum_j a_j^2 w_j^2
    (w = hi - lo). N = 4096 Saltelli samples: the estimates within 0.02 (SALib's own confidence
    half-widths are about 0.01 here)."""
    s = two_parameter_study(tmp_path, "sobol", "samples = 4096\nseed = 5", '''
        "wheelset.gamma" = { range = [0.04, 0.06] }
        "primary.k_x_p" = { range = [4e5, 6e5] }
        "primary.k_y_p" = { range = [4e5, 6e5] }
        ''')
    x = design_samples(s)
    a = np.array([1000.0, 2e-4, 1e-4])  # per unit: effects over the ranges 20, 40, 20
    share = (a * np.array([0.02, 2e5, 2e5])) ** 2
    share /= share.sum()
    r = sobol_indices(s, x @ a)
    np.testing.assert_allclose(r["S1"], share, atol=0.02)
    np.testing.assert_allclose(r["ST"], share, atol=0.02)
    assert r["names"] == s.paths


def test_morris_indices_of_a_linear_function(tmp_path):
    """Y = sum a_i x_i: every elementary effect of x_i is a_i (hi_i - lo_i) exactly (SALib divides by
    the step in the unit cube), so mu* = |a_i| w_i and sigma = 0."""
    s = two_parameter_study(tmp_path, "morris", "samples = 5\nlevels = 4\nseed = 5", '''
        "wheelset.gamma" = { range = [0.04, 0.06] }
        "primary.k_x_p" = { range = [4e5, 6e5] }
        ''')
    x = design_samples(s)
    a = np.array([-1000.0, 2e-4])
    r = morris_indices(s, x, x @ a)
    np.testing.assert_allclose(r["mu_star"], [20.0, 40.0], rtol=1e-9)
    np.testing.assert_allclose(r["mu"], [-20.0, 40.0], rtol=1e-9)
    np.testing.assert_allclose(r["sigma"], [0.0, 0.0], atol=1e-6)


def test_progress_line_says_done_total_rate_time_left_and_failures():
    import io

    from validation.study.engine import StudyProgress, auto_batch_size

    t = [0.0]
    out = io.StringIO()
    p = StudyProgress("s", total=10, done=2, failed=0, stream=out, period=5.0, clock=lambda: t[0])
    t[0] = 2.0
    p.update(3, 1)  # 3 new samples in 2 s: 1.5 samples/s, 5 left: about 3 s
    assert out.getvalue() == "study s: 5 of 10 samples (50.0 %), 1.5 samples/s, about 3 s left, 1 failed\n"
    t[0] = 3.0
    p.update(1, 0)  # within the period: not printed
    assert out.getvalue().count("\n") == 1
    p.finish("done")
    assert out.getvalue().splitlines()[-1].endswith("6 of 10 samples (60.0 %), 1.33 samples/s, about 3 s left, "
                                                    "1 failed; done")
    # about eight tasks per worker, at most 32 samples each, at least one
    assert (auto_batch_size(10_000, 2), auto_batch_size(100, 2), auto_batch_size(3, 8)) == (32, 7, 1)


def test_automatic_batches_shrink_towards_the_end_and_cover_every_sample_once():
    from validation.study.engine import auto_batch_size, batch_sizes

    for n, w, largest in ((400, 2, 128), (100, 2, 128), (10_000, 2, 128), (2176, 3, 32), (3, 8, 32), (1, 1, 128),
                          (57, 1, 128)):
        sizes = batch_sizes(n, w, largest)
        assert sum(sizes) == n and min(sizes) >= 1 and max(sizes) <= largest
        assert sizes[0] == auto_batch_size(n, w, largest)
        assert all(a >= b for a, b in zip(sizes, sizes[1:-1]))  # non-increasing (the last: what is left)
        # guided: each is 1/(8 w) of what is left, between n / (64 w) and largest
        left = n
        for s in sizes:
            assert s == min(left, largest, max(-(-n // (64 * w)), -(-left // (8 * w))))
            left -= s
    # the tail: the last batches are a small share of the first (400 samples on 2 workers: 25 -> 4)
    sizes = batch_sizes(400, 2, 128)
    assert (sizes[0], sizes[-1], len(sizes)) == (25, 4, 43)
