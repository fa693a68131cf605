"""The on-disk cache (railcore.disk_cache) and the contact tables kept in it; `railhunt cases`
without contact tables; a light `import validation.cli`.

Every test points RAILHUNT_CACHE_DIR at its own tmp_path (monkeypatch), so none touches the
user's cache or the session cache of tests/conftest.py.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from railcore import disk_cache
from railcore.case_file import builtin_case_header, builtin_case_names, load_case
from railcore.errors import CaseError
from railcore.geometry import profile_contact
from railcore.geometry.profile_contact import (
    DISK_NAMESPACE,
    REFINED_DISK_NAMESPACE,
    ContactTable,
    clear_contact_cache,
    contact_table,
    refined_contact_table,
)
from railcore.profiles import Profile, TrackLayout, conical_wheel, knife_edge_rail, manchester_benchmark_profiles

NS = "test_namespace"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty cache folder of this test, and no table left in the process's LRU."""
    root = tmp_path / "cache"
    monkeypatch.setenv(disk_cache.CACHE_ENV, str(root))
    clear_contact_cache()
    yield root
    clear_contact_cache()


@pytest.fixture
def computations(monkeypatch):
    """Counts the contact tables actually computed (not read from a cache)."""
    calls = []
    real = profile_contact._compute_table

    def counting(*args, **kwargs):
        calls.append(args[3].size)  # number of y values
        return real(*args, **kwargs)

    monkeypatch.setattr(profile_contact, "_compute_table", counting)
    return calls


def _entries(root, namespace):
    folder = root / namespace
    return sorted(folder.iterdir()) if folder.is_dir() else []


# --------------------------------------------------------------------------------------------------
# Location and keys
# --------------------------------------------------------------------------------------------------


def test_cache_dir_from_the_environment(tmp_path):
    home = os.path.expanduser("~")
    assert disk_cache.cache_dir({}) == disk_cache.Path(home) / ".cache" / "railhunt"
    assert disk_cache.cache_dir({"XDG_CACHE_HOME": str(tmp_path)}) == tmp_path / "railhunt"
    # the XDG spec: a relative XDG_CACHE_HOME is invalid and ignored
    assert disk_cache.cache_dir({"XDG_CACHE_HOME": "relative/dir"}) == disk_cache.Path(home) / ".cache" / "railhunt"
    # RAILHUNT_CACHE_DIR wins over XDG_CACHE_HOME
    assert disk_cache.cache_dir({"XDG_CACHE_HOME": "/x", "RAILHUNT_CACHE_DIR": str(tmp_path / "c")}) == tmp_path / "c"
    for off in ("off", "OFF", "none", "0", "false", " Off "):
        assert disk_cache.cache_dir({"RAILHUNT_CACHE_DIR": off}) is None


def test_entry_key_has_the_versions_and_only_string_parts():
    import numpy
    import scipy

    key = disk_cache.entry_key("ns", a="1")
    assert key["numpy"] == numpy.__version__ and key["scipy"] == scipy.__version__
    assert key["python"] == sys.version.split()[0] and key["namespace"] == "ns" and key["a"] == "1"
    with pytest.raises(TypeError):
        disk_cache.entry_key("ns", a=1.0)
    with pytest.raises(ValueError):
        disk_cache.entry_key("ns", numpy="1.0")
    # the file name follows the whole key
    assert disk_cache.key_digest(key) != disk_cache.key_digest(disk_cache.entry_key("ns", a="2"))


def test_source_digest_follows_the_source_bytes(tmp_path, monkeypatch):
    pkg = tmp_path / "digest_probe_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "mod.py").write_text("X = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(disk_cache, "_SOURCE_DIGESTS", {})
    d_mod = disk_cache.source_digest("digest_probe_pkg.mod")
    d_pkg = disk_cache.source_digest("digest_probe_pkg")
    assert d_mod != d_pkg
    (pkg / "mod.py").write_text("X = 2\n")
    monkeypatch.setattr(disk_cache, "_SOURCE_DIGESTS", {})  # a new process
    assert disk_cache.source_digest("digest_probe_pkg.mod") != d_mod
    assert disk_cache.source_digest("digest_probe_pkg") != d_pkg   # a package covers its files
    with pytest.raises(ValueError):
        disk_cache.source_digest("digest_probe_pkg.missing")


# --------------------------------------------------------------------------------------------------
# Entries: round trip, damage, atomic writes
# --------------------------------------------------------------------------------------------------


def test_store_and_load_round_trip(cache):
    key = disk_cache.entry_key(NS, what="round trip")
    assert disk_cache.load(NS, key) == (False, None)
    value = {"a": np.arange(5.0), "b": "text"}
    path = disk_cache.store(NS, key, value)
    assert path == disk_cache.entry_path(NS, key, cache) and path.is_file()
    hit, got = disk_cache.load(NS, key)
    assert hit
    np.testing.assert_array_equal(got["a"], value["a"])
    assert got["b"] == "text"
    assert [p.name for p in _entries(cache, NS)] == [path.name]      # no temporary file left


def _damaged(data: bytes) -> dict[str, bytes]:
    """Every kind of bad entry: truncated at several places, one flipped bit, empty, foreign."""
    flipped = bytearray(data)
    flipped[-10] ^= 0x01
    return {"truncated payload": data[:-1], "truncated header": data[:len(disk_cache.MAGIC) + 5],
            "half": data[: len(data) // 2], "flipped bit": bytes(flipped), "empty": b"",
            "foreign": b"not a cache entry at all\n" + data}


def test_damaged_entries_are_misses_and_get_rewritten(cache):
    key = disk_cache.entry_key(NS, what="damage")
    path = disk_cache.store(NS, key, [1.0, 2.0, 3.0])
    good = path.read_bytes()
    for name, bad in _damaged(good).items():
        path.write_bytes(bad)
        assert disk_cache.load(NS, key) == (False, None), name
        computed = []
        value = disk_cache.cached(NS, key, lambda: computed.append(1) or [4.0, 5.0])
        assert computed == [1] and value == [4.0, 5.0], name                    # recomputed
        assert disk_cache.decode_entry(path.read_bytes(), key) == (True, [4.0, 5.0]), name  # replaced
        disk_cache.store(NS, key, [1.0, 2.0, 3.0])


def test_an_entry_of_another_key_is_a_miss(cache):
    key_a = disk_cache.entry_key(NS, what="a")
    key_b = disk_cache.entry_key(NS, what="b")
    path_a = disk_cache.store(NS, key_a, "value of a")
    # an intact entry of key a under the file name of key b (a collision, a copied file)
    path_b = disk_cache.entry_path(NS, key_b, cache)
    path_b.write_bytes(path_a.read_bytes())
    assert disk_cache.load(NS, key_b) == (False, None)
    assert disk_cache.cached(NS, key_b, lambda: "value of b") == "value of b"
    assert disk_cache.load(NS, key_b) == (True, "value of b")
    assert disk_cache.load(NS, key_a) == (True, "value of a")


def test_unpicklable_payload_is_a_miss(cache):
    # intact checksum, but the payload names a class that does not exist (removed from the code)
    import hashlib
    import json

    key = disk_cache.entry_key(NS, what="unpicklable")
    payload = b"\x80\x04\x95\x1c\x00\x00\x00\x00\x00\x00\x00\x8c\x0cno_such_mod\x94\x8c\x03Foo\x94\x93\x94."
    header = {"key": key, "size": len(payload), "sha256": hashlib.sha256(payload).hexdigest()}
    data = disk_cache.MAGIC + json.dumps(header, sort_keys=True).encode() + b"\n" + payload
    assert disk_cache.decode_entry(data, key) == (False, None)


def test_write_is_atomic_for_concurrent_readers(cache):
    """A reader polling the entry while it is rewritten again and again sees one of the written
    values every time, never a partial entry (which would be a miss)."""
    key = disk_cache.entry_key(NS, what="concurrent")
    values = [np.full(200_000, float(k)) for k in range(2)]   # 1.6 MB: a write takes many syscalls
    disk_cache.store(NS, key, values[0])
    stop = threading.Event()
    seen = {"reads": 0, "bad": 0}

    def reader():
        while not stop.is_set():
            hit, got = disk_cache.load(NS, key)
            seen["reads"] += 1
            if not (hit and got.shape == (200_000,) and got[0] in (0.0, 1.0) and np.all(got == got[0])):
                seen["bad"] += 1

    t = threading.Thread(target=reader)
    t.start()
    try:
        for k in range(30):
            disk_cache.store(NS, key, values[k % 2])
    finally:
        stop.set()
        t.join()
    assert seen["reads"] > 0 and seen["bad"] == 0
    assert [p.suffix for p in _entries(cache, NS)] == [".pkl"]


def test_the_entry_appears_only_complete(cache, monkeypatch):
    """At the rename the temporary file already holds the whole entry, in the entry's folder, and
    the entry itself is not there yet (or still the old one)."""
    key = disk_cache.entry_key(NS, what="rename")
    target = disk_cache.entry_path(NS, key, cache)
    real_replace = os.replace
    checked = []

    def replace(src, dst):
        assert os.path.dirname(src) == os.path.dirname(dst) == str(target.parent)
        assert os.path.basename(src).startswith(disk_cache.TMP_PREFIX)
        assert not target.exists()
        assert disk_cache.decode_entry(open(src, "rb").read(), key) == (True, "complete")
        checked.append(1)
        real_replace(src, dst)

    monkeypatch.setattr(disk_cache.os, "replace", replace)
    disk_cache.store(NS, key, "complete")
    assert checked == [1] and disk_cache.load(NS, key) == (True, "complete")


def test_a_failed_write_leaves_no_file_and_keeps_the_old_entry(cache, monkeypatch):
    key = disk_cache.entry_key(NS, what="failed write")
    disk_cache.store(NS, key, "old")

    def fail(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(disk_cache.os, "fsync", fail)
    assert disk_cache.store(NS, key, "new") is None
    assert disk_cache.load(NS, key) == (True, "old")
    assert len(_entries(cache, NS)) == 1                                   # the temporary file is gone


def test_stale_temporary_files_are_removed(cache):
    key = disk_cache.entry_key(NS, what="stale")
    folder = disk_cache.entry_path(NS, key, cache).parent
    folder.mkdir(parents=True)
    stale = folder / (disk_cache.TMP_PREFIX + "killed.pkl")
    fresh = folder / (disk_cache.TMP_PREFIX + "writing.pkl")
    stale.write_bytes(b"half an entry")
    fresh.write_bytes(b"half an entry")
    old = time.time() - 2 * disk_cache.STALE_TMP_AGE_S
    os.utime(stale, (old, old))
    disk_cache.store(NS, key, 1)
    assert not stale.exists()
    assert fresh.exists()        # might belong to a live writer


def test_disabled_cache_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv(disk_cache.CACHE_ENV, "off")
    monkeypatch.chdir(tmp_path)
    key = disk_cache.entry_key(NS, what="off")
    assert disk_cache.store(NS, key, 1) is None
    assert disk_cache.load(NS, key) == (False, None)
    assert disk_cache.cached(NS, key, lambda: 2) == 2
    assert list(tmp_path.iterdir()) == []


def test_unwritable_cache_is_not_an_error(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache folder should be")
    monkeypatch.setenv(disk_cache.CACHE_ENV, str(blocker))
    key = disk_cache.entry_key(NS, what="unwritable")
    assert disk_cache.store(NS, key, 1) is None
    assert disk_cache.cached(NS, key, lambda: 3) == 3


def test_clear_removes_entries_only(cache):
    disk_cache.store(NS, disk_cache.entry_key(NS, what="x"), 1)
    disk_cache.store("other", disk_cache.entry_key("other", what="y"), 2)
    foreign = cache / "other" / "notes.txt"
    foreign.write_text("not ours")
    assert disk_cache.clear(NS) == 1
    assert not (cache / NS).exists()
    assert disk_cache.clear() == 1
    assert foreign.exists()


# --------------------------------------------------------------------------------------------------
# Contact tables on disk
# --------------------------------------------------------------------------------------------------

YS = np.array([-0.004, 0.0, 0.003])

#: Where the cone on knife edges sits: cheap tables (exact contact, no search) for the cache
#: mechanics; the S1002/UIC60 pair is used where jumps are needed.
CONE_LAYOUT = TrackLayout(rail_origin=0.75, wheel_origin=0.75)


def _cone_pair():
    return conical_wheel(0.05), knife_edge_rail()


def _assert_same(a, b, where="table"):
    """Recursive equality of tables and their contacts, NaN equal to NaN, bit for bit."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        np.testing.assert_array_equal(a, b, err_msg=where, strict=True)
    elif dataclasses.is_dataclass(a):
        assert type(a) is type(b), where
        for f in dataclasses.fields(a):
            _assert_same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, (tuple, list)):
        assert type(a) is type(b) and len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b)):
            _assert_same(x, y, f"{where}[{k}]")
    elif isinstance(a, float) and np.isnan(a):
        assert isinstance(b, float) and np.isnan(b), where
    else:
        assert a == b, where


def test_table_from_disk_equals_a_fresh_computation(cache, computations):
    wheel, rail = _cone_pair()
    fresh = contact_table(wheel, rail, CONE_LAYOUT, YS, cache=False)
    assert computations == [3] and not cache.exists()          # cache=False: no disk either
    first = contact_table(wheel, rail, CONE_LAYOUT, YS)
    assert computations == [3, 3] and len(_entries(cache, DISK_NAMESPACE)) == 1
    clear_contact_cache()                                       # as a new process
    again = contact_table(wheel, rail, CONE_LAYOUT, YS)
    assert computations == [3, 3]                               # read from disk
    assert again is not first and isinstance(again, ContactTable)
    _assert_same(again, fresh)                                  # bit for bit, v_l/v_r NaN included
    assert np.all(np.isnan(again.v_l))
    with pytest.raises(ValueError):                             # read-only, as computed tables
        again.r_l[0] = 0.0
    assert contact_table(wheel, rail, CONE_LAYOUT, YS) is again     # then from the process's LRU


def test_damaged_table_entry_is_recomputed_and_replaced(cache, computations):
    wheel, rail = _cone_pair()
    contact_table(wheel, rail, CONE_LAYOUT, YS)
    (path,) = _entries(cache, DISK_NAMESPACE)
    good = path.read_bytes()
    for name, bad in _damaged(good).items():
        path.write_bytes(bad)
        clear_contact_cache()
        n = len(computations)
        table = contact_table(wheel, rail, CONE_LAYOUT, YS)
        assert len(computations) == n + 1, name
        assert path.read_bytes() != bad, name
        clear_contact_cache()
        _assert_same(contact_table(wheel, rail, CONE_LAYOUT, YS), table)
        assert len(computations) == n + 1, name                   # the rewritten entry is good


def _perturbed(profile: Profile, **changes) -> Profile:
    return Profile(profile.kind, changes.pop("y", profile.y), changes.pop("z", profile.z), name=profile.name,
                   source=profile.source, inclination=profile.inclination, flange_back=profile.flange_back,
                   point=profile.point, spline=changes.pop("spline", profile.spline), lam=profile.lam)


def test_any_change_of_the_inputs_misses(cache, computations, monkeypatch):
    wheel, rail = _cone_pair()
    contact_table(wheel, rail, CONE_LAYOUT, YS)
    z = wheel.z.copy()
    z[len(z) // 2] += 1e-12                                     # one profile point, by 1 pm
    variants = {
        "wheel data": (_perturbed(wheel, z=z), rail, CONE_LAYOUT, YS, {}),
        "wheel spline": (_perturbed(wheel, spline="pchip"), rail, CONE_LAYOUT, YS, {}),
        "rail data": (wheel, Profile("rail", [1e-12], [0.0], name=rail.name, point=True), CONE_LAYOUT, YS, {}),
        "wheel name": (dataclasses.replace(wheel, name="another cone"), rail, CONE_LAYOUT, YS, {}),
        "layout": (wheel, rail, TrackLayout(rail_origin=0.75, wheel_origin=0.75, r0=0.45), YS, {}),
        "y values": (wheel, rail, CONE_LAYOUT, YS * (1 + 1e-15), {}),
        "option": (wheel, rail, CONE_LAYOUT, YS, {"two_point_tol": 2e-4}),
    }
    for name, (w, r, layout, ys, options) in variants.items():
        clear_contact_cache()
        n = len(computations)
        contact_table(w, r, layout, ys, **options)
        assert len(computations) == n + 1, name
    assert len(_entries(cache, DISK_NAMESPACE)) == 1 + len(variants)
    # the same inputs again: all from disk
    clear_contact_cache()
    n = len(computations)
    contact_table(wheel, rail, CONE_LAYOUT, YS)
    assert len(computations) == n
    # edited code: the source digest of either computing module differs -> a miss
    for module in profile_contact.TABLE_SOURCE_MODULES:
        monkeypatch.setitem(disk_cache._SOURCE_DIGESTS, module, "0" * 64 + module)
        clear_contact_cache()
        contact_table(wheel, rail, CONE_LAYOUT, YS)
        n += 1
        assert len(computations) == n, module


def test_refined_table_is_one_disk_entry_equal_to_a_fresh_computation(cache, computations):
    wheel, rail = manchester_benchmark_profiles()
    ys = np.array([0.006, 0.0065])                             # the 6.25 mm flange jump between
    first = refined_contact_table(wheel, rail, TrackLayout(), ys)
    assert first.jumps and first.y.size > ys.size
    assert len(computations) >= 2                              # the given grid, then refined ones
    assert len(_entries(cache, REFINED_DISK_NAMESPACE)) == 1
    # only the given grid goes to disk as a plain table (case loading reads it); not the refined ones
    assert len(_entries(cache, DISK_NAMESPACE)) == 1
    clear_contact_cache()
    n = len(computations)
    again = refined_contact_table(wheel, rail, TrackLayout(), ys)
    assert len(computations) == n                              # one read, nothing computed
    assert again is not first
    _assert_same(again, first)                                 # equal to the computation above
    # the unit is keyed by the given grid and options: other options miss
    clear_contact_cache()
    refined_contact_table(wheel, rail, TrackLayout(), ys[:1])
    assert len(computations) == n + 1


def test_tables_without_a_disk_cache_are_the_same(tmp_path, monkeypatch, computations):
    monkeypatch.setenv(disk_cache.CACHE_ENV, "off")
    monkeypatch.chdir(tmp_path)
    clear_contact_cache()
    wheel, rail = _cone_pair()
    table = contact_table(wheel, rail, CONE_LAYOUT, YS)
    _assert_same(table, contact_table(wheel, rail, CONE_LAYOUT, YS, cache=False))
    assert list(tmp_path.iterdir()) == []
    clear_contact_cache()


# --------------------------------------------------------------------------------------------------
# railhunt cases: no contact table; a light start-up
# --------------------------------------------------------------------------------------------------


def test_cases_computes_no_contact_table(monkeypatch, capsys):
    # the session's cache (tests/conftest.py): the whole S1002 case is loaded by other tests too
    from validation.cli import main

    expected = []
    for name in builtin_case_names(include_profile_cases=True, include_vehicle_cases=True):
        case = load_case(name)                                  # the whole case, as before
        expected.append(f"{name:40s} {case.kinematics:9s} {case.description}")
    assert any("s1002" in line for line in expected)            # a profile case is listed

    def forbidden(*args, **kwargs):
        raise AssertionError("railhunt cases computed or looked up a contact table / loaded a case")

    for name in ("contact_table", "refined_contact_table", "_compute_table", "_table"):
        monkeypatch.setattr(profile_contact, name, forbidden)
    monkeypatch.setattr("railcore.case_file.load_case", forbidden)
    monkeypatch.setattr("railcore.case_file.case_from_mapping", forbidden)
    clear_contact_cache()
    capsys.readouterr()
    assert main(["cases"]) == 0
    assert capsys.readouterr().out.splitlines() == expected


def test_case_header_is_validated():
    header = builtin_case_header("s1002_uic60_wheelset")
    assert header.kinematics == "exact" and header.model == "suspended_wheelset"
    with pytest.raises(CaseError, match="no built-in case"):
        builtin_case_header("no_such_case")


def test_import_of_the_cli_is_light():
    """``import validation.cli`` and building its parser (``railhunt cases``, ``--help``) load none of
    the heavy packages: numba, exudyn, matplotlib, scipy's optimize/interpolate/special."""
    code = ("import sys, validation.cli as c; c.build_parser(); "
            "print(' '.join(sorted(m for m in sys.modules if m.split('.')[0] in ('numba', 'exudyn', 'matplotlib', "
            "'llvmlite') or m.startswith(('scipy.optimize', 'scipy.interpolate', 'scipy.special')))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == []


def test_a_profile_command_builds_each_table_once(cache, monkeypatch):
    """What nonlinear-speed builds in one process on an empty cache (the case, the native and the
    Exudyn simulators, the linear critical speed): every distinct table is computed once, and a
    second process (the LRU emptied) computes none."""
    from validation import nonlinear_cli

    grids = []
    real = profile_contact._compute_table

    def counting(*args, **kwargs):
        grids.append(np.asarray(args[3], float).tobytes())
        return real(*args, **kwargs)

    monkeypatch.setattr(profile_contact, "_compute_table", counting)

    def one_process():
        case = load_case("s1002_uic60_wheelset")
        nonlinear_cli.make_simulator(case, "native", 1e-8)
        nonlinear_cli.make_simulator(case, "exudyn", 1e-8)
        nonlinear_cli.linear_critical_speed(case)

    one_process()
    assert grids and len(grids) == len(set(grids)), f"{len(grids)} tables computed, {len(set(grids))} distinct"
    built = len(grids)
    clear_contact_cache()
    one_process()
    assert len(grids) == built  # all from disk
