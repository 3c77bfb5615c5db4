"""make fmu: the FMI 2.0 and FMI 3.0 Co-Simulation FMUs of the generated controller.

    python -m codegen.emit.fmu_build MODULE:FUNCTION [--name WalkerXController] [--out build/fmu]

Each FMU holds modelDescription.xml, the linux64 / x86_64-linux binary, and the C sources flat in
sources/ (runtime_c/*.c, *.h, the FMU glue of runtime_c/fmu/, generated/<robot>/, OSQP's embedded
sources, the generated value-reference table) with buildDescription.xml, so `fmpy compile`
rebuilds it; documentation/ carries OSQP's licence and the reference run (tests/golden/fmu_*).
The FMI headers come from the installed fmpy at build time; nothing third-party is committed.

Products: OUT/<name>.fmu (FMI 2.0) and OUT/<name>_fmi3.fmu (FMI 3.0); OUT/src (the flat
sources), OUT/obj (objects, rebuilt when a source or header is newer).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from codegen.control.spec import ControllerSpec
from codegen.emit import fmu_description
from codegen.emit.osqp_sources import copy_sources
from codegen.spec_reference import spec_from_reference

ROOT = Path(__file__).resolve().parents[2]
RUNTIME = ROOT / "runtime_c"
REFERENCE = ROOT / "tests" / "golden"
REFERENCE_FILES = ("fmu_reference_in.csv", "fmu_reference_out.csv")
PLATFORM = {2: "linux64", 3: "x86_64-linux"}
ADAPTER = {2: "fmu_fmi2.c", 3: "fmu_fmi3.c"}
WARNINGS = RUNTIME / "warnings.mk"  # the warning policy of every C build, written once


def warning_policy(path: Path = WARNINGS) -> dict[str, list[str]]:
    """The `NAME := flags` lines of runtime_c/warnings.mk: WARN (everything), OSQP_FLAGS and
    CASADI_FLAGS (what code we do not write is spared)."""
    policy = {}
    for line in path.read_text().splitlines():
        name, sep, flags = line.partition(":=")
        if sep and not line.startswith("#"):
            policy[name.strip()] = flags.split()
    return policy


_POLICY = warning_policy()
WARN, OSQP_FLAGS, CASADI_FLAGS = _POLICY["WARN"], _POLICY["OSQP_FLAGS"], _POLICY["CASADI_FLAGS"]
ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # fixed timestamps: the same inputs give the same archive


class FmuBuildError(RuntimeError):
    pass


def fmi_headers() -> Path:
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def _copy_flat(files: list[Path], dest: Path, origin: dict[str, Path]) -> None:
    for f in files:
        if f.name in origin and origin[f.name] != f:
            raise FmuBuildError(f"two sources share the name {f.name}: {origin[f.name]} and {f}")
        origin[f.name] = f
        target = dest / f.name
        if not target.exists() or target.read_bytes() != f.read_bytes():
            shutil.copyfile(f, target)


def stage_sources(spec: ControllerSpec, name: str, generated: Path, osqp: Path, src: Path) -> dict[str, list[str]]:
    """Writes the flat source folder; returns {'common': [...], 2: [...], 3: [...]} (.c names)."""
    src.mkdir(parents=True, exist_ok=True)
    origin: dict[str, Path] = {}
    ours = sorted(RUNTIME.glob("*.[ch]")) + sorted((RUNTIME / "fmu").glob("*.[ch]"))
    gen = sorted(p for p in generated.iterdir() if p.suffix in (".c", ".h"))
    third = sorted((osqp / "src").glob("*.c")) + sorted((osqp / "inc").glob("*/*.h"))
    _copy_flat(ours + gen + third, src, origin)
    h, c = fmu_description.variables_c(spec, name)
    for fname, text in (("fmu_variables.h", h), ("fmu_variables.c", c)):
        if fname in origin:
            raise FmuBuildError(f"{fname} clashes with {origin[fname]}")
        p = src / fname
        if not p.exists() or p.read_text() != text:
            p.write_text(text)
    adapters = set(ADAPTER.values())
    common = sorted(n for n in [*origin, "fmu_variables.c"] if n.endswith(".c") and n not in adapters)
    return {"common": common, 2: common + [ADAPTER[2]], 3: common + [ADAPTER[3]]}


def _flags(fname: str, third_party: set[str]) -> list[str]:
    if fname.endswith("_workspace.c") or fname in third_party:
        return OSQP_FLAGS
    if fname.endswith("_functions.c"):
        return CASADI_FLAGS
    return []


def compile_objects(src: Path, obj: Path, names: list[str], cc: str, third_party: set[str]) -> None:
    """Compiles src/<name> -> obj/<name>.o when the object is older than any source or header."""
    obj.mkdir(parents=True, exist_ok=True)
    newest_header = max(p.stat().st_mtime for p in src.glob("*.h"))
    inc = ["-I", str(src), "-I", str(fmi_headers())]
    base = [cc, "-std=c99", "-O3", "-fPIC", "-fvisibility=hidden", *WARN]

    def one(fname: str) -> None:
        o = obj / (fname + ".o")
        s = src / fname
        if o.exists() and o.stat().st_mtime >= max(s.stat().st_mtime, newest_header):
            return
        cmd = base + _flags(fname, third_party) + inc + ["-c", str(s), "-o", str(o)]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise FmuBuildError(f"compiling {fname} failed:\n{' '.join(cmd)}\n{r.stderr}")

    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        list(pool.map(one, names))


def link(obj: Path, names: list[str], out: Path, cc: str) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = [cc, "-shared", "-o", str(out)] + [str(obj / (n + ".o")) for n in names] + ["-lm"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise FmuBuildError(f"linking {out.name} failed:\n{' '.join(cmd)}\n{r.stderr}")


def _headers(src: Path) -> list[str]:
    return sorted(p.name for p in src.glob("*.h"))


def zip_folder(folder: Path, archive: Path) -> None:
    tmp = archive.with_suffix(".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for p in sorted(folder.rglob("*")):
            if p.is_file():
                info = zipfile.ZipInfo(p.relative_to(folder).as_posix(), ZIP_DATE)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                z.writestr(info, p.read_bytes())
    tmp.replace(archive)


def reference_stop_time() -> float:
    """End of the reference run: the default experiment's stop time."""
    lines = (REFERENCE / REFERENCE_FILES[1]).read_text().splitlines()
    return float(lines[-1].split(",")[0])


def build(
    spec: ControllerSpec,
    name: str,
    out: Path,
    generated: Path,
    osqp: Path | None = None,
    cc: str | None = None,
) -> dict[int, Path]:
    """Builds both FMUs into `out`; returns {2: path, 3: path}."""
    cc = cc or os.environ.get("CC", "cc")
    manifest = json.loads((generated / "manifest.json").read_text())
    fmu_description.check_against_manifest(spec, manifest)
    out = Path(out)
    if osqp is None or not (osqp / "src").exists():
        osqp = copy_sources(out / "osqp")
    src, obj = out / "src", out / "obj"
    sets = stage_sources(spec, name, generated, osqp, src)
    third_party = {p.name for p in (osqp / "src").glob("*.c")}
    compile_objects(src, obj, sets["common"] + [ADAPTER[2], ADAPTER[3]], cc, third_party)
    stop = reference_stop_time()
    products = {}
    for fmi in (2, 3):
        stage = out / f"stage{fmi}"
        if stage.exists():
            shutil.rmtree(stage)
        sources = sets[fmi]
        (stage / "sources").mkdir(parents=True)
        for f in sources + _headers(src):
            shutil.copyfile(src / f, stage / "sources" / f)
        (stage / "sources" / "buildDescription.xml").write_text(fmu_description.build_description(name, sources))
        (stage / "modelDescription.xml").write_text(fmu_description.model_description(spec, name, fmi, sources, stop))
        link(obj, sources, stage / "binaries" / PLATFORM[fmi] / f"{name}.so", cc)
        docs = stage / "documentation"
        (docs / "licenses").mkdir(parents=True)
        for lic in osqp.glob("LICENSE*"):
            shutil.copyfile(lic, docs / "licenses" / f"OSQP_{lic.name}")
        (docs / "reference").mkdir()
        for f in REFERENCE_FILES:
            shutil.copyfile(REFERENCE / f, docs / "reference" / f)
        (docs / "variables.md").write_text(
            f"# {name}: FMU variables (generated from spec {spec.hash()[:16]})\n\n"
            + fmu_description.summary_table(spec)
        )
        archive = out / (f"{name}.fmu" if fmi == 2 else f"{name}_fmi3.fmu")
        zip_folder(stage, archive)
        products[fmi] = archive
    return products


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec", help="MODULE:FUNCTION returning a ControllerSpec")
    parser.add_argument("--name", help="model name and identifier (default <Robot>Controller)")
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "fmu")
    parser.add_argument("--generated", type=Path, help="generated code folder (default generated/<robot>)")
    parser.add_argument("--osqp", type=Path, default=ROOT / "build" / "osqp", help="OSQP embedded sources")
    args = parser.parse_args(argv)
    spec = spec_from_reference(args.spec)
    name = args.name or f"{spec.name.capitalize()}Controller"
    generated = args.generated or ROOT / "generated" / spec.name
    try:
        products = build(spec, name, args.out, generated, args.osqp)
    except (FmuBuildError, fmu_description.FmuDescriptionError) as exc:
        print(f"fmu: {exc}", file=sys.stderr)
        return 1
    for fmi, path in products.items():
        print(f"wrote {path} (FMI {fmi}.0 Co-Simulation, spec {spec.hash()[:16]})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
