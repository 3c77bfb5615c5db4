"""The FMU's variables, generated from the controller's layouts: modelDescription.xml (FMI 2.0 and
3.0), the C value-reference table of the FMU glue, and buildDescription.xml.

Nothing here is kept in sync by hand: the inputs are the blocks of `input_layout`, the outputs
those of `output_layout` plus the statuses, the tunable parameters those of `param_layout` (the
same blocks, offsets, units and docs as `ctl_param_info`), each block one scalar variable per
element, named in FMI's structured convention (`q[3]`, `k_p`; matrices by column-major element index,
`wrench[10]` = right mx). Value reference =
position in one table shared by both FMI versions: 0 is `time`, then inputs, outputs, statuses,
parameters. The spec hash is the FMI 2 GUID and the FMI 3 instantiation token.
"""

from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from codegen.control.layout import Block, Layout
from codegen.control.qps import QP_LABELS
from codegen.control.signals import input_layout, output_layout, param_layout, param_values
from codegen.control.spec import ControllerSpec
from codegen.control.status import CONTROLLER_STATUS
from codegen.emit.c_text import c_string
from codegen.emit.stamp import GENERATOR, VERSION, stamp_line

DT_TOLERANCE = 1e-9  # [s] how far a communication point may sit from the controller's tick grid
_COMPONENTS = ("x", "y", "z", "rx", "ry", "rz")
_WRENCH_COMPONENTS = ("fx", "fy", "fz", "mx", "my", "mz")
_SIDES = ("left", "right")

# SI base-unit exponents of the unit words the layouts use (kg, m, s, rad).
_BASE = {
    "kg": {"kg": 1},
    "m": {"m": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
}


class FmuDescriptionError(ValueError):
    """A layout cannot be turned into FMI variables (an unknown unit word, a name clash)."""


@dataclass(frozen=True)
class Unit:
    """An FMI unit: name in Modelica syntax ('N.m/rad') and its SI base-unit exponents."""

    name: str
    base: tuple[tuple[str, int], ...]


def parse_unit(text: str) -> Unit:
    """'N m s/rad' -> Unit('N.m.s/rad', kg 1, m 2, s -1, rad -1); '1' -> dimensionless."""
    text = text.strip()
    if text == "1":
        return Unit("1", ())
    num, _, den = text.partition("/")
    exps: dict[str, int] = {}
    names = []
    for part, sign in ((num, 1), (den, -1)):
        words = []
        for word in part.split():
            base, _, power = word.partition("^")
            k = int(power) if power else 1
            if base == "1" and sign == 1 and k == 1:
                words.append("1")
                continue
            if base not in _BASE:
                raise FmuDescriptionError(f"unit {text!r}: unknown unit word {base!r} (known: {', '.join(_BASE)})")
            for b, e in _BASE[base].items():
                exps[b] = exps.get(b, 0) + sign * k * e
            words.append(base + (str(k) if k != 1 else ""))
        names.append(".".join(words))
    name = names[0] + ("/" + names[1] if den else "")
    order = ("kg", "m", "s", "rad")
    return Unit(name, tuple((b, exps[b]) for b in order if exps.get(b)))


@dataclass(frozen=True)
class Variable:
    """One scalar FMI variable. kind: time, input, output, status, parameter; offset: index into
    the C vector of that kind (u, y, the status table, CtlParams.values)."""

    name: str
    vr: int
    kind: str
    offset: int
    type: str  # 'Real' or 'Integer'
    unit: str | None
    description: str
    start: float | None = None

    @property
    def causality(self) -> str:
        return {"time": "independent", "status": "output"}.get(self.kind, self.kind)

    @property
    def variability(self) -> str:
        return {"time": "continuous", "input": "continuous", "parameter": "tunable"}.get(self.kind, "discrete")

    @property
    def initial(self) -> str | None:
        return {"input": None, "parameter": "exact", "output": "calculated", "status": "calculated"}.get(self.kind)


def _element_units(block: Block) -> list[str | None]:
    """Unit of each element (column-major). 'A | B' on 6-row blocks: rows 1-3 A, rows 4-6 B
    (the [linear; angular] convention); on other shapes there is no single unit."""
    rows, cols = block.shape
    if "|" not in block.unit:
        return [block.unit] * block.size
    lin, ang = (s.strip() for s in block.unit.split("|"))
    if rows % 6:
        return [None] * block.size
    return [lin if (r % 6) < 3 else ang for _ in range(cols) for r in range(rows)]


def _element_labels(block: Block, joints: tuple[str, ...]) -> list[str]:
    rows, cols = block.shape
    if block.size == 1:
        return [""]
    if rows == len(joints) and cols == 1:
        return list(joints)
    if rows % 6 == 0:
        comps = _WRENCH_COMPONENTS if block.unit.startswith("N |") else _COMPONENTS
        groups = rows // 6 * cols
        labels = []
        for c in range(cols):
            for r in range(rows):
                g = c * rows // 6 + r // 6
                labels.append((f"{_SIDES[g]} " if groups == 2 else "") + comps[r % 6])
        return labels
    return [f"element {k + 1}" for k in range(block.size)]


def _element_names(block: Block) -> list[str]:
    """'k_p', 'q[1]'..'q[14]'; a matrix block by its column-major element index ('wrench[1]'..
    'wrench[12]': left fx..mz, right fx..mz), the order of the C vector and of CtlInput.wrench
    (CSV tools split column names at commas, so no 'wrench[1,2]')."""
    if block.size == 1:
        return [block.name]
    return [f"{block.name}[{k + 1}]" for k in range(block.size)]


def _block_variables(layout: Layout, kind: str, joints, first_vr: int, start: np.ndarray | None) -> list[Variable]:
    out = []
    for b in layout.blocks:
        k0 = layout.offset(b.name)
        for k, (name, unit, label) in enumerate(zip(_element_names(b), _element_units(b), _element_labels(b, joints))):
            doc = b.doc + (f" ({label})" if label else "")
            if unit is None and b.unit:
                doc += f" [{b.unit}]"
            value = None if start is None else float(start[k0 + k])
            out.append(Variable(name, first_vr + len(out), kind, k0 + k, "Real", unit, doc, value))
    return out


def variables(spec: ControllerSpec) -> list[Variable]:
    """Every FMU variable, in value-reference order (vr == index)."""
    joints = spec.robot.joints
    n = len(joints)
    u, y, p = input_layout(n), output_layout(n), param_layout(spec)
    out = [Variable("time", 0, "time", 0, "Real", "s", "simulation time")]
    out += _block_variables(u, "input", joints, len(out), np.zeros(u.size))
    out += _block_variables(y, "output", joints, len(out), None)
    codes = ", ".join(f"{k} {name}" for k, (name, _) in enumerate(CONTROLLER_STATUS))
    out.append(Variable("status", len(out), "status", 0, "Integer", None, f"worst CtlStatus of the last step: {codes}"))
    for k, label in enumerate(QP_LABELS):
        out.append(
            Variable(
                f"qp_status[{k + 1}]",
                len(out),
                "status",
                k + 1,
                "Integer",
                None,
                f"CtlQpStatus of the {label} in the last tick: 0 solved, 1 iteration limit, 2 infeasible, "
                "3 failed, 4 not solved",
            )
        )
    out += _block_variables(p, "parameter", joints, len(out), p.pack_numeric(param_values(spec)))
    names = [v.name for v in out]
    if len(set(names)) != len(names):
        raise FmuDescriptionError("two FMU variables have the same name")
    return out


def units(vs: list[Variable]) -> list[Unit]:
    seen: dict[str, Unit] = {}
    for v in vs:
        if v.unit is not None:
            unit = parse_unit(v.unit)
            seen.setdefault(unit.name, unit)
    return [seen[k] for k in sorted(seen)]


def _unit_name(v: Variable) -> str | None:
    return None if v.unit is None else parse_unit(v.unit).name


def _num(x: float) -> str:
    return repr(float(x))


def _attrs(**kw) -> str:
    return "".join(f" {k}={quoteattr(str(v))}" for k, v in kw.items() if v is not None)


def _unit_definitions(vs: list[Variable]) -> list[str]:
    lines = ["  <UnitDefinitions>"]
    for unit in units(vs):
        base = "".join(f' {b}="{e}"' for b, e in unit.base)
        lines += [f"    <Unit name={quoteattr(unit.name)}>", f"      <BaseUnit{base}/>", "    </Unit>"]
    return lines + ["  </UnitDefinitions>"]


LOG_CATEGORIES = (
    ("logStatusWarning", "degraded controller ticks (a QP failed, a sensor value out of range) and refused calls"),
    ("logStatusError", "errors: invalid calls, arguments or values"),
    ("logEvents", "state-machine transitions, controller status back to ok"),
)


def _header_comment(spec_hash: str) -> str:
    return f"<!-- {stamp_line(spec_hash)[3:-3]} -->"


def model_description(spec: ControllerSpec, name: str, fmi: int, source_files: list[str], stop_time: float) -> str:
    """modelDescription.xml of the FMI `fmi` (2 or 3) Co-Simulation FMU `name`."""
    if fmi not in (2, 3):
        raise ValueError(f"fmi must be 2 or 3, got {fmi}")
    vs = variables(spec)
    h = spec.hash()
    desc = (
        f"{spec.name} clamping controller (Ren, Huang, Zhao): one ctl_step every {spec.dt * 1e3:g} ms;"
        f" up to {spec.instances} instances per process"
    )
    common = dict(
        modelName=name,
        description=desc,
        generationTool=f"{GENERATOR} {VERSION}",
        variableNamingConvention="structured",
    )
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', _header_comment(h)]
    if fmi == 2:
        lines.append(f"<fmiModelDescription{_attrs(fmiVersion='2.0', guid=h, **common, numberOfEventIndicators=0)}>")
        lines.append(
            "  <CoSimulation"
            + _attrs(
                modelIdentifier=name,
                canHandleVariableCommunicationStepSize="false",
                canInterpolateInputs="false",
                canBeInstantiatedOnlyOncePerProcess="false",  # up to spec.instances (ctl.c's pool)
                canGetAndSetFMUstate="false",
                canSerializeFMUstate="false",
                providesDirectionalDerivative="false",
            )
            + ">"
        )
        lines += ["    <SourceFiles>"] + [f"      <File name={quoteattr(f)}/>" for f in source_files]
        lines += ["    </SourceFiles>", "  </CoSimulation>"]
    else:
        lines.append(f"<fmiModelDescription{_attrs(fmiVersion='3.0', instantiationToken=h, **common)}>")
        lines.append(
            "  <CoSimulation"
            + _attrs(
                modelIdentifier=name,
                canBeInstantiatedOnlyOncePerProcess="false",  # up to spec.instances (ctl.c's pool)
                canGetAndSetFMUState="false",
                canSerializeFMUState="false",
                providesDirectionalDerivatives="false",
                providesAdjointDerivatives="false",
                canHandleVariableCommunicationStepSize="false",
                fixedInternalStepSize=_num(spec.dt),
                hasEventMode="false",
            )
            + "/>"
        )
    lines += _unit_definitions(vs)
    lines.append("  <LogCategories>")
    lines += [f"    <Category{_attrs(name=n, description=d)}/>" for n, d in LOG_CATEGORIES]
    lines.append("  </LogCategories>")
    lines.append(f"  <DefaultExperiment{_attrs(startTime='0.0', stopTime=_num(stop_time), stepSize=_num(spec.dt))}/>")
    lines.append("  <ModelVariables>")
    for v in vs:
        lines += _variable_xml(v, fmi)
    lines.append("  </ModelVariables>")
    lines += _model_structure(vs, fmi)
    lines.append("</fmiModelDescription>")
    return "\n".join(lines) + "\n"


def _variable_xml(v: Variable, fmi: int) -> list[str]:
    head = _attrs(
        name=v.name,
        valueReference=v.vr,
        description=v.description,
        causality=v.causality,
        variability=v.variability,
        initial=v.initial,
    )
    start = None if v.start is None else (_num(v.start) if v.type == "Real" else str(int(v.start)))
    if fmi == 3:
        tag = "Float64" if v.type == "Real" else "Int32"
        extra = _attrs(unit=_unit_name(v), start=start) if v.type == "Real" else _attrs(start=start)
        return [f"    <{tag}{head}{extra}/>"]
    extra = _attrs(unit=_unit_name(v), start=start) if v.type == "Real" else _attrs(start=start)
    return [f"    <ScalarVariable{head}>", f"      <{v.type}{extra}/>", "    </ScalarVariable>"]


def _model_structure(vs: list[Variable], fmi: int) -> list[str]:
    """Outputs change only in doStep (no direct feedthrough: dependencies empty); before the
    first step they are the hold command, which depends on the inputs (InitialUnknowns)."""
    outs = [v for v in vs if v.causality == "output"]
    lines = ["  <ModelStructure>"]
    if fmi == 2:
        index = {v.vr: k + 1 for k, v in enumerate(vs)}
        lines.append("    <Outputs>")
        lines += [f'      <Unknown index="{index[v.vr]}" dependencies=""/>' for v in outs]
        lines += ["    </Outputs>", "    <InitialUnknowns>"]
        lines += [f'      <Unknown index="{index[v.vr]}"/>' for v in outs]
        lines.append("    </InitialUnknowns>")
    else:
        lines += [f'    <Output valueReference="{v.vr}" dependencies=""/>' for v in outs]
        lines += [f'    <InitialUnknown valueReference="{v.vr}"/>' for v in outs]
    return lines + ["  </ModelStructure>"]


def build_description(name: str, source_files: list[str]) -> str:
    """sources/buildDescription.xml: one C99 source set, headers beside the sources."""
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<fmiBuildDescription fmiVersion="3.0">',
        f"  <BuildConfiguration modelIdentifier={quoteattr(name)}>",
        '    <SourceFileSet language="C99">',
    ]
    lines += [f"      <SourceFile name={quoteattr(f)}/>" for f in source_files]
    lines += ['      <IncludeDirectory name="."/>', "    </SourceFileSet>", '    <Library name="m"/>']
    lines += ["  </BuildConfiguration>", "</fmiBuildDescription>"]
    return "\n".join(lines) + "\n"


_KIND_C = {"time": "FMU_TIME", "input": "FMU_INPUT", "output": "FMU_OUTPUT", "status": "FMU_STATUS"}


def variables_c(spec: ControllerSpec, name: str) -> tuple[str, str]:
    """(fmu_variables.h, fmu_variables.c): the value-reference table the glue reads and writes by."""
    vs = variables(spec)
    n = len(spec.robot.joints)
    u, y, p = input_layout(n), output_layout(n), param_layout(spec)
    stamp = stamp_line(spec.hash())
    h = [
        stamp,
        "/* The FMU's variables, by value reference (codegen/emit/fmu_description.py). */",
        "#ifndef FMU_VARIABLES_H",
        "#define FMU_VARIABLES_H",
        "",
        f"#define FMU_MODEL_NAME {c_string(name)}",
        f"#define FMU_TOKEN {c_string(spec.hash())}  /* spec hash: GUID / instantiation token */",
        f"#define FMU_NU {u.size}",
        f"#define FMU_NY {y.size}",
        f"#define FMU_NP {p.size}",
        f"#define FMU_N_STATUS {1 + len(QP_LABELS)}  /* status, qp_status[CTL_NQP] */",
        f"#define FMU_N_VARIABLES {len(vs)}",
        f"#define FMU_DT_TOLERANCE {_num(DT_TOLERANCE)}  /* [s] */",
        "",
        "typedef enum { FMU_TIME, FMU_INPUT, FMU_OUTPUT, FMU_STATUS, FMU_PARAMETER } FmuKind;",
        "",
        "typedef struct {",
        "  const char* name;",
        "  FmuKind kind;",
        "  int offset;  /* into u, y, the status table or CtlParams.values */",
        "} FmuVariable;",
        "",
        "extern const FmuVariable fmu_variables[FMU_N_VARIABLES];",
        "",
        "#endif /* FMU_VARIABLES_H */",
    ]
    c = [stamp, '#include "fmu_variables.h"', "", "const FmuVariable fmu_variables[FMU_N_VARIABLES] = {"]
    for v in vs:
        c.append(f"  {{{c_string(v.name)}, {_KIND_C.get(v.kind, 'FMU_PARAMETER')}, {v.offset}}},  /* vr {v.vr} */")
    c.append("};")
    return "\n".join(h) + "\n", "\n".join(c) + "\n"


def check_against_manifest(spec: ControllerSpec, manifest: dict) -> None:
    """Raises FmuDescriptionError unless generated/ was made from this spec with these layouts."""
    if manifest.get("spec_hash") != spec.hash():
        raise FmuDescriptionError(
            f"generated code is from spec {str(manifest.get('spec_hash'))[:16]}, not {spec.hash()[:16]}: "
            "run make generate"
        )
    n = len(spec.robot.joints)
    for lay in (input_layout(n), output_layout(n), param_layout(spec)):
        want = {b.name: [lay.offset(b.name), b.shape[0], b.shape[1]] for b in lay.blocks}
        if manifest["layouts"].get(lay.name) != want:
            raise FmuDescriptionError(f"layout {lay.name} differs from generated/: run make generate")


def summary_rows(spec: ControllerSpec) -> list[tuple[str, str, str, str]]:
    """(variable, causality, unit, description), one row per block: 'q[1..14]', 'k_p', ..."""
    vs = variables(spec)
    groups: dict[str, list[Variable]] = {}
    for v in vs:
        groups.setdefault(v.name.split("[")[0], []).append(v)
    n = len(spec.robot.joints)
    docs = {b.name: b.doc for lay in (input_layout(n), output_layout(n), param_layout(spec)) for b in lay.blocks}
    rows = []
    for base, members in groups.items():
        v = members[0]
        shown = f"{base}[1..{len(members)}]" if len(members) > 1 else base
        names = []
        for m in members:
            u = _unit_name(m)
            if u and u not in names:
                names.append(u)
        doc = docs.get(base, v.description if len(members) == 1 else v.description.split(" of the ")[0])
        rows.append((shown, v.causality, ", ".join(names), doc))
    return rows


def summary_table(spec: ControllerSpec) -> str:
    """Markdown table of summary_rows (the FMU's documentation/variables.md)."""
    lines = ["| variable | causality | unit | description |", "| --- | --- | --- | --- |"]
    lines += [f"| {a} | {b} | {c} | {escape(d).replace('|', chr(92) + '|')} |" for a, b, c, d in summary_rows(spec)]
    return "\n".join(lines) + "\n"
