"""lingp_mpc_ros.cbuild: one build per source hash, atomic under concurrent builders, clear errors."""

from __future__ import annotations

import ctypes
import subprocess
import sys
import textwrap

import pytest

from lingp_mpc_ros import cbuild

pytestmark = pytest.mark.skipif(cbuild.find_compiler() is None, reason="no C compiler (`cc`)")

SOURCE = "double twice(double x) { return 2.0 * x; }\n"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LINGP_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_built_once_per_source_and_flags(tmp_path, cache):
    src = tmp_path / "twice.c"
    src.write_text(SOURCE)
    lib = cbuild.cached_shared_library(src, ["-O2"])
    assert lib.parent == cache and lib.is_file()
    f = ctypes.CDLL(str(lib)).twice
    f.restype, f.argtypes = ctypes.c_double, [ctypes.c_double]
    assert f(1.25) == 2.5
    stamp = lib.stat().st_mtime_ns
    assert cbuild.cached_shared_library(src, ["-O2"]) == lib and lib.stat().st_mtime_ns == stamp  # not rebuilt
    assert cbuild.cached_shared_library(src, ["-O1"]) != lib  # other flags, other file
    src.write_text(SOURCE.replace("2.0", "3.0"))
    assert cbuild.cached_shared_library(src, ["-O2"]) != lib  # edited source, other file
    assert not list(cache.glob(".*"))  # no temporary file left behind


def test_concurrent_builders_all_get_a_complete_library(tmp_path, cache):
    """Four processes build the same source at once (as pytest-xdist workers may): each loads
    what it gets back, and one file is left."""
    src = tmp_path / "twice.c"
    src.write_text(SOURCE)
    script = textwrap.dedent(f"""
        import ctypes, sys
        from lingp_mpc_ros import cbuild
        lib = cbuild.cached_shared_library({str(src)!r}, ["-O2"])
        f = ctypes.CDLL(str(lib)).twice
        f.restype, f.argtypes = ctypes.c_double, [ctypes.c_double]
        sys.exit(0 if f(2.0) == 4.0 else 1)
    """)
    procs = [subprocess.Popen([sys.executable, "-c", script]) for _ in range(4)]
    assert [p.wait(timeout=120) for p in procs] == [0, 0, 0, 0]
    assert len(list(cache.glob("*.so"))) == 1 and not list(cache.glob(".*"))


def test_errors_name_the_cause(tmp_path, cache, monkeypatch):
    src = tmp_path / "broken.c"
    src.write_text("double broken(double x) { return x +; }\n")
    with pytest.raises(cbuild.BuildError, match="broken.c"):
        cbuild.cached_shared_library(src, ["-O2"])
    assert not list(cache.glob("*"))  # nothing cached, no temporary file
    monkeypatch.setattr(cbuild, "find_compiler", lambda: None)
    with pytest.raises(cbuild.BuildError, match="`cc` is not on PATH"):
        cbuild.cached_shared_library(src, ["-O2"])
