"""The per-process reuse a study's samples rely on (docs/studies.md, "Cost"): a case's profile pair
built once for the same profile objects and [profiles] values (``railcore.case_file._profiles``),
one creep computation for the two sides of a wheelset on the same pair and load, and the local
cluster's worker settings (``validation.study.engine.LOCAL_WORKER_CONFIG``).

Each reuse is checked both ways: the same inputs hit (the very object comes back, equal to a fresh
build), a changed input misses and changes the result.
"""

from __future__ import annotations

import copy
import os
import shutil

import pytest

from railcore import case_file
from railcore.case_file import case_from_mapping, get_parameter, load_case, with_parameters
from railcore.contact_loads import static_creep_coefficients
from railcore.profiles import PROFILE_DIR

from profile_cases import GOOD


def changed(section, key, value):
    data = copy.deepcopy(GOOD)
    data[section][key] = value
    return data


def fresh(data, **kw):
    """The case read with the pair cache empty (what the reader built before the cache)."""
    saved = case_file._PAIRS.snapshot()
    case_file._PAIRS.clear()
    try:
        return case_from_mapping(data, "p.toml", **kw)
    finally:
        case_file._PAIRS.restore(saved)


def test_profile_pair_reused_for_the_same_inputs_and_rebuilt_for_changed_ones():
    a = case_from_mapping(GOOD, "p.toml").wheelset.profile
    b = case_from_mapping(copy.deepcopy(GOOD), "q.toml").wheelset.profile
    assert b is a  # hit: the pair, its table and its centred contact are not built again
    ref = fresh(GOOD).wheelset.profile
    assert ref is not a and ref == a and ref.table() is a.table() and ref.a == a.a
    # a changed table setting, layout key or rolling radius is a new pair with its own table
    for data, what in ((changed("profiles", "y_max", 0.0025), "y_max"),
                       (changed("profiles", "n_table", 43), "n_table"),
                       (changed("wheelset", "r_0", 0.45), "r_0")):
        c = case_from_mapping(data, "p.toml").wheelset.profile
        assert c is not a and c != a, what
        assert c.table() is not a.table(), what
        assert c == fresh(data).wheelset.profile, what


def test_profile_pair_of_a_rewritten_profile_file_is_rebuilt(tmp_path):
    wheel = tmp_path / "wheel.prw"
    shutil.copy(os.path.join(PROFILE_DIR, "MBench_S1002_v3.prw"), wheel)
    data = changed("profiles", "wheel", str(wheel))
    a = case_from_mapping(data, "p.toml", base_dir=tmp_path).wheelset.profile
    assert case_from_mapping(data, "p.toml", base_dir=tmp_path).wheelset.profile is a
    # the same path with other contents (the wheel shifted 0.1 mm up by its file's shift.z, a new
    # size and time): the file is read again, and a new pair built with its own wheel and table
    text = wheel.read_text()
    assert "shift.z        = +0.000000000000000e+00" in text
    wheel.write_text(text.replace("shift.z        = +0.000000000000000e+00", "shift.z        = +1.0e-01"))
    st = wheel.stat()
    os.utime(wheel, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    b = case_from_mapping(data, "p.toml", base_dir=tmp_path).wheelset.profile
    assert b is not a and b.wheel is not a.wheel and b.wheel.digest != a.wheel.digest
    assert b.table() is not a.table()
    assert b.wheel.z == pytest.approx(a.wheel.z + 1e-4, abs=1e-12) or b.wheel.z == pytest.approx(a.wheel.z - 1e-4,
                                                                                               abs=1e-12)


def test_car_sides_on_one_pair_share_one_creep_computation_that_follows_the_load():
    base = load_case("manchester_car")
    m_w = get_parameter(base, "wheelset.w2.m_w")
    heavier = with_parameters(base, {"wheelset.w2.m_w": 1.02 * m_w})
    for case in (base, heavier):
        v = case.vehicle
        for j, w in enumerate(v.wheelsets):
            creep = v.creep[j]
            assert creep.left is creep.right  # one computation for both sides
            # ... and it is the coefficient of that wheelset's own pair and load
            assert creep.left.coefficients == static_creep_coefficients(w, creep.left.material).scaled(
                creep.left.reduction)
    # the changed mass moves w2's load and with it its coefficients; b2's wheelsets keep theirs
    assert heavier.vehicle.wheelsets[1].W > base.vehicle.wheelsets[1].W
    assert heavier.vehicle.creep[1].left.coefficients.f11 > base.vehicle.creep[1].left.coefficients.f11
    assert heavier.vehicle.creep[2].left.coefficients == base.vehicle.creep[2].left.coefficients
    # the profile pair is the base case's (nothing of it changed)
    assert heavier.vehicle.wheelsets[1].profile is base.vehicle.wheelsets[1].profile


def test_local_cluster_workers_run_without_profiler_and_trim_threshold_and_a_slower_tick():
    pytest.importorskip("distributed")
    from validation.study.engine import _connect

    def settings():
        import dask

        return (os.environ.get("MALLOC_TRIM_THRESHOLD_"), dask.config.get("distributed.worker.profile.enabled"),
                dask.config.get("distributed.admin.tick.interval"))

    import dask

    assert dask.config.get("distributed.worker.profile.enabled") is True  # the default this changes
    client, cluster = _connect(None, 1)
    try:
        assert list(client.run(settings).values()) == [(None, False, "1s")]
    finally:
        client.close()
        cluster.close()
    assert dask.config.get("distributed.worker.profile.enabled") is True  # only for that cluster


def _submodel_fields(wm):
    return (repr(wm.case), wm.z_ref, wm.rolling_radius, wm.side_creep, wm.forces, wm.creep_table,
            [(lk.mass, lk.inertia.tolist()) for lk in wm.chain.links])


def test_wheelset_on_a_known_pair_reuses_its_contact_part_and_equals_its_own_build():
    from native_model.vehicle import model as vm
    from native_model.vehicle.wheelset_linkage import wheelset_submodel

    base = case_from_mapping(GOOD, "p.toml")
    heavier = with_parameters(base, {"wheelset.m_w": 1.05 * base.wheelset.m_w, "primary.k_y_p": 0.8e6})
    wider = case_from_mapping(changed("profiles", "y_max", 0.0025), "p.toml")
    a, b, c = (vm.vehicle_model(case).parts[0].wheelset for case in (base, heavier, wider))
    # the same pair object: the contact part is the one built before, the rest the wheelset's own
    assert heavier.wheelset.profile is base.wheelset.profile
    assert b.kinematics is a.kinematics and b.chain is not a.chain
    # another pair: its own kinematics and table
    assert wider.wheelset.profile is not base.wheelset.profile
    assert c.kinematics is not a.kinematics and c.kinematics.table is not a.kinematics.table
    assert c.kinematics.y_max > a.kinematics.y_max
    for case, got in ((base, a), (heavier, b), (wider, c)):
        vehicle = vm.vehicle_of_suspended_wheelset(case)
        own = wheelset_submodel(vehicle, 1, case.kinematics, got.forces, case.speed, case.name)
        assert _submodel_fields(got) == _submodel_fields(own)
        assert got.kinematics.table is own.kinematics.table
    # a changed mass and stiffness are in the reused model (not the known one's)
    assert b.case.wheelset.m_w == 1.05 * a.case.wheelset.m_w and b.chain.links[4].mass == b.case.wheelset.m_w
    assert b.case.primary.k_y_p == 0.8e6 != a.case.primary.k_y_p


def test_identity_cache_is_a_bounded_lru_keyed_on_identity_and_values():
    from railcore.identity_cache import IdentityCache

    cache = IdentityCache(2, "test")
    a, a_twin, b = [1.0], [1.0], [2.0]  # a_twin == a but another object
    calls = []

    def build(tag):
        return lambda: calls.append(tag) or tag

    assert cache.get((a,), ("x", 1), build("a1")) == "a1"
    assert cache.get((a,), ("x", 1), build("again")) == "a1"  # hit: same object, equal values
    assert cache.get((a_twin,), ("x", 1), build("twin")) == "twin"  # an equal object is not the same one
    assert cache.get((a,), ("x", 2), build("a2")) == "a2"  # another value; evicts the least recent (a, 1)
    assert len(cache) == 2 and calls == ["a1", "twin", "a2"]
    assert cache.get((a,), ("x", 1), build("a1 rebuilt")) == "a1 rebuilt"  # evicted, so rebuilt
    assert cache.get((a,), ("x", 2), build("no")) == "a2"  # kept: that rebuild evicted the twin
    assert cache.get((a_twin,), ("x", 1), build("twin rebuilt")) == "twin rebuilt"  # evicted
    # an unhashable value is built every time and not kept
    assert cache.get((b,), ([1],), build("u1")) == "u1" and cache.get((b,), ([1],), build("u2")) == "u2"
    assert len(cache) == 2 and (cache.hits, cache.misses) == (2, 7)
    # an entry keeps its objects alive, so a recycled id cannot alias another object
    cache.clear()
    cache.get((object(),), (), build("first"))
    assert cache.get((object(),), (), build("second")) == "second"
    with pytest.raises(ValueError, match="size must be >= 1"):
        IdentityCache(0)


def test_profile_pairs_and_pair_models_share_the_identity_cache_type():
    from native_model.vehicle import model as vm
    from railcore.identity_cache import IdentityCache

    assert isinstance(case_file._PAIRS, IdentityCache) and isinstance(vm._PAIR_MODELS, IdentityCache)
    assert case_file._PAIRS.size == vm._PAIR_MODELS.size == 64


def _uneven_car_samples():
    """The built-in car and two of its samples that change every wheelset's and frame's masses and
    inertias (the profile pair, and so the wheelsets' kinematics objects, stay the base case's)."""
    base = load_case("manchester_car")
    changes = {}
    for j, f in enumerate((1.03, 0.97, 1.05, 0.95), start=1):
        for key in ("m_w", "I_x_w", "I_y_w", "I_z_w"):
            changes[f"wheelset.w{j}.{key}"] = f * get_parameter(base, f"wheelset.w{j}.{key}")
    for b, f in (("b1", 1.04), ("b2", 0.96)):
        for key in ("m_b", "I_x_b", "I_z_b"):
            changes[f"bogie.{b}.{key}"] = f * get_parameter(base, f"bogie.{b}.{key}")
    changes["carbody.m_c"] = 1.02 * get_parameter(base, "carbody.m_c")
    return base, with_parameters(base, changes)


def test_mass_matrix_from_kept_pose_kinematics_equals_its_fresh_build_and_follows_the_inertias():
    import numpy as np

    from native_model.vehicle import part_jacobians as pj
    from native_model.vehicle.model import vehicle_model

    base, sample = _uneven_car_samples()
    rng = np.random.default_rng(3)
    models = [vehicle_model(base), vehicle_model(sample)]
    assert models[1].parts[0].wheelset.kinematics is models[0].parts[0].wheelset.kinematics  # the kept key
    blocks = {}
    for model in models:
        for q0 in (None, 1e-3 * rng.standard_normal(model.n_dof)):
            M = pj.mass_matrix(model, q0)
            x = np.zeros(model.n_dof) if q0 is None else q0
            for part, s in zip(model.parts, model.slices().values()):
                direct = pj._mass_block_direct(part, x[s])  # the exact twin, no kept kinematics
                assert np.array_equal(M[s, s], direct), part.body.name  # entry by entry, bit for bit
                assert np.array_equal(pj._mass_block(part, x[s]), direct), part.body.name
                blocks.setdefault((part.body.name, q0 is None), []).append(direct)
    # a changed mass or inertia changes its block though the pose kinematics are the kept ones
    for (name, _), (a, b) in blocks.items():
        assert not np.array_equal(a, b), name
    hits = pj._POSES.hits
    pj.mass_matrix(models[1])
    assert pj._POSES.hits > hits  # the second model's blocks came from the kept kinematics


def test_pose_kinematics_key_follows_the_pose_and_the_chain_geometry():
    import numpy as np

    from native_model.vehicle import part_jacobians as pj
    from native_model.vehicle.model import vehicle_model

    base = load_case("manchester_car")
    model = vehicle_model(base)
    wheelset = next(p for p in model.parts if p.is_wheelset)
    frame = next(p for p in model.parts if not p.is_wheelset)
    for part in (wheelset, frame):
        k = len(part.free)
        x0, x1 = np.zeros(k), np.full(k, 2e-3)
        d0, N0, _ = pj._pose_kinematics(part, x0)
        d1, N1, _ = pj._pose_kinematics(part, x1)
        assert not np.array_equal(N0, N1) or not np.array_equal(d0.R, d1.R)  # another pose, other kinematics
        assert np.array_equal(pj._mass_block(part, x1), pj._mass_block_direct(part, x1))
    # a floating body moved (another chain geometry): its own kinematics, not the kept ones
    higher = with_parameters(base, {"carbody.h_c": 1.1 * get_parameter(base, "carbody.h_c")})
    c0 = model.part("c")
    c1 = vehicle_model(higher).part("c")
    assert pj._chain_geometry(c0.chain) != pj._chain_geometry(c1.chain)
    x = np.full(len(c1.free), 1e-2)
    assert pj._pose_kinematics(c0, x)[0] is not pj._pose_kinematics(c1, x)[0]
    assert np.array_equal(pj._mass_block(c1, x), pj._mass_block_direct(c1, x))


def test_packed_wheelset_tables_are_kept_per_table_and_flange_and_equal_a_fresh_pack():
    import numpy as np

    from native_model.vehicle.model import vehicle_model
    from native_model.wheelset import compiled_dynamics as wc
    from railcore.contact_model import ContactForceModel
    from railcore.flange import FlangeContact

    base, sample = _uneven_car_samples()
    fields = ("breakpoints", "reg_interval", "edges", "reg_flange", "origin", "coef")

    def packed(wm):
        cw = wc.compile_wheelset(wm)
        return [getattr(cw, k) for k in fields], cw.params

    def fresh(wm):
        fl = wm.forces.flange
        return list(wc._pack_tables(wm.kinematics, wm.creep_table, fl))

    flanged = ContactForceModel(flange=FlangeContact())
    narrower = ContactForceModel(flange=FlangeContact(clearance=0.8 * FlangeContact().clearance))
    runs = {}
    for name, case, forces in (("base", base, None), ("sample", sample, None), ("flange", base, flanged),
                               ("narrower", base, narrower)):
        wm = vehicle_model(case, forces=forces).parts[0].wheelset
        got, params = packed(wm)
        again, _ = packed(wm)
        assert all(a is not b for a, b in zip(got, again))  # each packed wheelset has its own arrays
        for k, a, b in zip(fields, got, fresh(wm)):  # bit for bit the packing done afresh
            assert np.array_equal(a, b) and a.dtype == b.dtype and a.flags.c_contiguous, (name, k)
        runs[name] = (wm, got, params)
    # the sample's wheelset: the same table (a hit), its own masses in params
    assert runs["sample"][0].kinematics is runs["base"][0].kinematics
    assert not np.array_equal(runs["sample"][2], runs["base"][2])
    # on the very same table, a flange cuts the regions and its clearance moves the cuts: other packings
    from dataclasses import replace

    wm = runs["base"][0]
    cuts = [wc.compile_wheelset(replace(wm, forces=f)).breakpoints for f in (ContactForceModel(), flanged, narrower)]
    assert cuts[1].size > cuts[0].size and cuts[1].size == cuts[2].size and not np.array_equal(cuts[1], cuts[2])
    for f, got in zip((ContactForceModel(), flanged, narrower), cuts):
        assert np.array_equal(got, wc._pack_tables(wm.kinematics, wm.creep_table, f.flange)[0])


def test_hertz_axis_ratio_kept_by_curvature_ratio_equals_its_root_solved_afresh():
    from railcore.contact import hertz

    for y in (0.05, 0.3, 0.3 + 1e-12, 0.77):
        first, again = hertz.hertz_axis_ratio(y), hertz.hertz_axis_ratio(y)
        assert first == again == hertz._axis_ratio_root(y)  # bit for bit the fresh brentq
    assert hertz.hertz_axis_ratio(0.3) != hertz.hertz_axis_ratio(0.3 + 1e-12)  # another ratio, its own root
    assert hertz.hertz_axis_ratio(1.0) == 1.0
    # a sample of the car with a heavier wheelset (another load, the same curvatures) takes the kept root
    base = load_case("manchester_car")
    hits = hertz._AXIS_RATIOS.hits
    with_parameters(base, {"wheelset.w1.m_w": 1.01 * get_parameter(base, "wheelset.w1.m_w")})
    assert hertz._AXIS_RATIOS.hits > hits


def test_with_parameters_keeps_its_changed_document_and_resolved_paths_and_equals_a_fresh_read():
    from dataclasses import replace

    from railcore.case_document import plain_tables
    from railcore.errors import CaseError

    base = load_case("manchester_car")
    before = plain_tables(base.document.tables)
    m_w = get_parameter(base, "wheelset.w2.m_w")
    sample = with_parameters(base, {"wheelset.w2.m_w": 1.02 * m_w, "primary.w1.k_x_p": 9e6})
    # the case is the one a fresh read of its tables gives (its own deep copy), its document those tables
    fresh_read = case_from_mapping(sample.document.to_dict(), sample.origin, base_dir=sample.document.base_dir)
    assert fresh_read == replace(sample, document=fresh_read.document)
    assert fresh_read.document.tables == sample.document.tables
    assert fresh_read.document.base_dir == sample.document.base_dir
    assert sample.document.tables["wheelset"]["w2"]["m_w"] == 1.02 * m_w
    assert sample.vehicle.wheelsets[1].m_w == 1.02 * m_w and sample.vehicle.primary[0].k_x_p == 9e6
    assert base.document.tables == before  # the base's document is not changed by the sample's
    assert get_parameter(base, "wheelset.w2.m_w") == m_w
    # a resolved path is kept (the same parts), another path resolves to its own, a bad one raises each time
    assert case_file._resolved_parts("a", "wheelset.w2.m_w", "car") == ("wheelset", "w2", "m_w")
    assert case_file._resolved_parts("b", "wheelset.w3.m_w", "car") == ("wheelset", "w3", "m_w")
    for source in ("first.toml", "second.toml"):
        with pytest.raises(CaseError, match=f"{source}: wheelset.w9.m_w: unknown component"):
            case_file._resolved_parts(source, "wheelset.w9.m_w", "car")
    with pytest.raises(CaseError, match="wheelset.w9.m_w: unknown component"):
        with_parameters(base, {"wheelset.w9.m_w": 1.0})


def test_identity_cache_shared_by_threads_keeps_its_bound_and_its_values():
    import threading

    from railcore.identity_cache import IdentityCache

    cache = IdentityCache(8, "threads")
    keys = [object() for _ in range(20)]
    errors = []

    def work(offset):
        try:
            for i in range(2000):
                k = keys[(i + offset) % len(keys)]
                assert cache.get((k,), ("v",), lambda k=k: id(k)) == id(k)
        except Exception as exc:  # pragma: no cover - what the test is for
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(t,)) for t in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and len(cache) <= 8 and cache.hits + cache.misses == 8000
