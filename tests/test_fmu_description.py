"""codegen/emit/fmu_description.py: the FMU's variables come from the layouts and the parameter
table, never by hand; both modelDescriptions parse; units are defined and SI-consistent."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from codegen.control.signals import input_layout, output_layout, param_layout, param_values
from codegen.emit import fmu_description as fd
from models.walkerx.controller import controller_spec

ROOT = Path(__file__).resolve().parents[1]
GEN = ROOT / "generated" / "walkerx"


@pytest.fixture(scope="module")
def spec():
    return controller_spec()


def test_value_references_follow_the_layouts(spec):
    vs = fd.variables(spec)
    assert [v.vr for v in vs] == list(range(len(vs)))
    n = len(spec.robot.joints)
    for kind, layout in (("input", input_layout(n)), ("output", output_layout(n)), ("parameter", param_layout(spec))):
        mine = [v for v in vs if v.kind == kind]
        assert [v.offset for v in mine] == list(range(layout.size)), kind
        for b in layout.blocks:
            k0 = layout.offset(b.name)
            names = [v.name for v in mine[k0 : k0 + b.size]]
            assert names == ([b.name] if b.size == 1 else [f"{b.name}[{k + 1}]" for k in range(b.size)]), b.name
    assert [v.name for v in vs if v.kind == "status"] == ["status", "qp_status[1]", "qp_status[2]", "qp_status[3]"]
    assert vs[0].name == "time" and vs[0].causality == "independent"


def test_parameters_match_ctl_param_info_and_the_default_values(spec):
    """The generated C's ctl_param_info (walkerx_config.c) and the FMU agree on names, offsets,
    sizes and units; the start values are the spec's."""
    table = re.findall(r'\{"(\w+)", (\d+), (\d+), "([^"]*)", "([^"]*)"\}', (GEN / "walkerx_config.c").read_text())
    params = {v.name: v for v in fd.variables(spec) if v.kind == "parameter"}
    values = param_layout(spec).pack_numeric(param_values(spec))
    assert sum(int(size) for _, _, size, _, _ in table) == len(params)
    for name, offset, size, unit, doc in table:
        offset, size = int(offset), int(size)
        names = [name] if size == 1 else [f"{name}[{k + 1}]" for k in range(size)]
        for k, vname in enumerate(names):
            v = params[vname]
            assert v.offset == offset + k and v.start == values[offset + k], vname
            assert v.description.startswith(doc), vname
            units = [s.strip() for s in unit.split("|")]
            assert v.unit == (units[0] if len(units) == 1 or k < 3 else units[1]), vname
            assert v.variability == "tunable" and v.initial == "exact"


def test_wrench_inputs_are_named_by_side_and_component(spec):
    w = {v.name: v for v in fd.variables(spec) if v.name.startswith("wrench[")}
    assert len(w) == 12
    assert w["wrench[1]"].description.endswith("(left fx)") and w["wrench[1]"].unit == "N"
    assert w["wrench[10]"].description.endswith("(right mx)") and w["wrench[10]"].unit == "N m"


@pytest.mark.parametrize(
    "text, name, base",
    [
        ("N m s/rad", "N.m.s/rad", (("kg", 1), ("m", 2), ("s", -1), ("rad", -1))),
        ("kg m^2", "kg.m2", (("kg", 1), ("m", 2))),
        ("1/s", "1/s", (("s", -1),)),
        ("1", "1", ()),
        ("rad/s", "rad/s", (("s", -1), ("rad", 1))),
    ],
)
def test_units_parse_to_modelica_names_and_si_exponents(text, name, base):
    assert fd.parse_unit(text) == fd.Unit(name, base)


def test_unknown_unit_words_are_refused():
    with pytest.raises(fd.FmuDescriptionError, match="furlong"):
        fd.parse_unit("furlong/s")


@pytest.mark.parametrize("fmi", [2, 3])
def test_model_description_parses_and_validates(spec, fmi, tmp_path):
    from fmpy import read_model_description
    from fmpy.validation import validate_model_description

    xml = fd.model_description(spec, "WalkerXController", fmi, ["a.c"], 0.2)
    path = tmp_path / "modelDescription.xml"
    path.write_text(xml)
    md = read_model_description(str(path), validate=True)
    assert validate_model_description(md, validate_variable_names=True, validate_model_structure=True) == []
    token = md.guid if fmi == 2 else md.instantiationToken
    assert token == spec.hash()
    assert md.coSimulation.canBeInstantiatedOnlyOncePerProcess is False  # up to spec.instances
    assert f"up to {spec.instances} instances per process" in md.description
    assert md.defaultExperiment.stepSize == "0.001"
    if fmi == 3:
        assert float(md.coSimulation.fixedInternalStepSize) == spec.dt
    byname = {v.name: v for v in md.modelVariables}
    assert byname["q[3]"].causality == "input" and byname["q[3]"].unit == "rad"
    assert byname["tau_l_hat[14]"].causality == "output" and byname["tau_l_hat[14]"].unit == "N.m"
    assert byname["mu"].variability == "tunable" and float(byname["mu"].start) == spec.mu
    assert byname["status"].type == ("Integer" if fmi == 2 else "Int32")
    # no direct feedthrough: the outputs change in doStep only
    assert all(u.dependencies == [] for u in md.outputs)


def test_c_table_lists_every_variable_in_vr_order(spec):
    h, c = fd.variables_c(spec, "WalkerXController")
    vs = fd.variables(spec)
    rows = re.findall(r'\{"([^"]+)", (FMU_\w+), (\d+)\},  /\* vr (\d+) \*/', c)
    assert [(r[0], int(r[2]), int(r[3])) for r in rows] == [(v.name, v.offset, v.vr) for v in vs]
    assert f'#define FMU_TOKEN "{spec.hash()}"' in h
    assert f"#define FMU_N_VARIABLES {len(vs)}" in h


def test_manifest_check_catches_a_stale_generation(spec):
    manifest = json.loads((GEN / "manifest.json").read_text())
    fd.check_against_manifest(spec, manifest)
    with pytest.raises(fd.FmuDescriptionError, match="make generate"):
        fd.check_against_manifest(controller_spec(mu=0.3), manifest)
