"""The spec hash where generated code meets its description: the ctypes loader refuses a library
of another spec, and `make lib` builds each generated folder (absolute paths too) into
build/<spec name>/, never leaving another spec's library in place of the one asked for."""

from __future__ import annotations

import ctypes
import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

from sim.ctl_library import DEFAULT_GENERATED, DEFAULT_LIBRARY, CtlError, CtlLibrary

ROOT = Path(__file__).resolve().parents[1]
OSQP = ROOT / "build" / "osqp"
HASH = json.loads((DEFAULT_GENERATED / "manifest.json").read_text())["spec_hash"]
OTHER = "0" * 56 + "deadbeef"


def _spec_hash(library: Path, spec_name: str = "walkerx") -> str:
    """<spec>_ctl_spec_hash() of a copy: dlopen hands back a library already loaded from the same
    path."""
    fd, copy = tempfile.mkstemp(suffix=".so")
    os.close(fd)
    shutil.copyfile(library, copy)
    lib = ctypes.CDLL(copy)
    os.unlink(copy)
    get = getattr(lib, f"{spec_name}_ctl_spec_hash")
    get.restype = ctypes.c_char_p
    return get().decode()


def _copy_with_hash(dest: Path, spec_hash: str, name: str = "walkerx") -> Path:
    """generated/walkerx copied to dest/<name> as if generated from a spec of that name and hash,
    its files dated 2020 (older than any object built today)."""
    out = dest / name
    out.mkdir(parents=True)
    for p in DEFAULT_GENERATED.iterdir():
        text = p.read_text().replace(HASH, spec_hash).replace("walkerx", name).replace("WALKERX", name.upper())
        target = out / p.name.replace("walkerx", name)
        target.write_text(text)
        os.utime(target, (1577836800, 1577836800))
    return out


def test_the_library_reports_the_spec_hash_of_its_manifest():
    assert _spec_hash(DEFAULT_LIBRARY) == HASH
    assert CtlLibrary().manifest["spec_hash"] == HASH


def test_the_loader_refuses_a_library_of_another_spec(tmp_path):
    manifest = json.loads((DEFAULT_GENERATED / "manifest.json").read_text())
    (tmp_path / "manifest.json").write_text(json.dumps(dict(manifest, spec_hash=OTHER)))
    with pytest.raises(CtlError, match=rf"built from spec {HASH[:16]}, but .* describes spec {OTHER[:16]}"):
        CtlLibrary(DEFAULT_LIBRARY, tmp_path)


def test_the_loader_refuses_a_library_without_a_spec_hash(tmp_path):
    src = tmp_path / "empty.c"
    src.write_text("int ctl_something(void) { return 0; }\n")
    lib = tmp_path / "libempty.so"
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(lib), str(src)], check=True)
    with pytest.raises(CtlError, match="no walkerx_ctl_spec_hash: it was built from another spec.*make lib"):
        CtlLibrary(lib, DEFAULT_GENERATED)


def _runtime_c_make(gen: Path, out: Path) -> subprocess.CompletedProcess:
    cmd = ["make", "-C", str(ROOT / "runtime_c"), "-j2", f"GEN={gen}", f"OSQP={OSQP}", f"OUT={out}", "OPT=-O0"]
    return subprocess.run(cmd + [str(out / "libctl.so")], capture_output=True, text=True)


def test_another_folder_of_older_files_built_into_the_same_place_rebuilds(tmp_path):
    """Same spec name, same OUT, files older than the objects: timestamps alone said 'up to date'
    and kept the first library; the stamp of GEN's path and hash rebuilds."""
    out = tmp_path / "out"
    r = _runtime_c_make(DEFAULT_GENERATED, out)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert _spec_hash(out / "libctl.so") == HASH
    other = _copy_with_hash(tmp_path / "other", OTHER)
    r = _runtime_c_make(other, out)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert _spec_hash(out / "libctl.so") == OTHER


def test_make_lib_builds_an_absolute_gen_into_the_folder_of_its_spec(tmp_path):
    gen = _copy_with_hash(tmp_path, OTHER, name="otherx")
    built = ROOT / "build" / "otherx"
    shutil.rmtree(built, ignore_errors=True)
    before = DEFAULT_LIBRARY.resolve().stat().st_mtime_ns
    try:
        r = subprocess.run(["make", "lib", f"GEN={gen}", "OPT=-O0"], cwd=ROOT, capture_output=True, text=True)
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
        assert f"lib: {built}/libctl.so (spec otherx {OTHER[:16]})" in r.stdout
        assert _spec_hash(built / "libctl.so", "otherx") == OTHER
        assert DEFAULT_LIBRARY.resolve().stat().st_mtime_ns == before  # the default's untouched
        assert _spec_hash(DEFAULT_LIBRARY) == HASH
    finally:
        shutil.rmtree(built, ignore_errors=True)


def test_make_lib_refuses_a_folder_without_generated_code(tmp_path):
    r = subprocess.run(["make", "lib", f"GEN={tmp_path}"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode != 0 and "holds no generated controller" in r.stdout + r.stderr
