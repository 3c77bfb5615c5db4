"""Shared fixtures: the WalkerX robot layer is exported once per session (cached in build/)."""

from __future__ import annotations

import numpy as np
import pytest

from codegen.robot.functions import load
from models.walkerx.robot import robot_spec

# What `make test-fast` (pytest -m "not slow") leaves out, in one place: a whole module, or
# module::test. Each takes seconds to minutes of the 2 cores: C builds (CMake, the bundle, a spec's
# library, the FMUs, the fuzzers), closed loops in MuJoCo, runtime sessions, the soak. The rest,
# the unit tests, run in under 3 minutes (`make test` runs everything).
SLOW = {
    "test_sim_outcomes.py",  # the paper's six scenarios closed loop
    "test_codegen_equivalence.py",  # the golden sequence, C against the reference
    "test_mode_equivalence.py",  # the pick-place sequence, C against the reference in every mode
    "test_pick_place.py",  # the whole task from open hands, closed loop (C, noise seeds, FMU)
    "test_fmu_build.py",
    "test_fmu_controller.py",
    "test_fuzz_smoke.py",
    "test_runtime_loop.py",
    "test_runtime_faults.py",
    "test_runtime_object_lost.py",
    "test_runtime_operator.py::test_open_hands_run_2_s_without_a_trip",  # live: ctl_runtime against MuJoCo
    "test_runtime_operator.py::test_a_refused_request_and_bad_operator_packets_change_nothing",
    "test_runtime_operator.py::test_a_close_without_contact_stops_in_open_and_reports",
    "test_runtime_operator.py::test_pick_place_through_the_runtime_and_the_robot_server",
    "test_clamp_edges.py",
    "test_friction_estimate.py::test_closed_loop_a_friction_of_0_3_is_found_and_the_squeeze_follows_it",
    "test_friction_estimate.py::test_closed_loop_a_preset_above_the_true_friction_is_caught_before_a_drop",
    "test_friction_estimate.py::test_closed_loop_a_heavier_load_holds_with_less_squeeze_than_the_fixed_mu",
    "test_friction_estimate.py::test_the_generated_c_equals_the_reference_through_probes_and_slips",
    "test_weight_feedforward.py::test_closed_loop_the_box_keeps_its_height_under_its_loads",
    "test_sim_plant_loop.py",
    "test_sim_sweep.py",
    "test_soak.py::test_a_short_soak_passes",
    "test_soak.py::test_an_undeclared_fault_is_an_unexplained_hold_and_fails_the_soak",
    "test_soak.py::test_a_short_soak_on_the_wall_clock_holds_1khz",
    "test_spec_properties.py::test_any_accepted_spec_generates_builds_and_steps",
    "test_codegen_build.py::test_cmake_build_with_gcc_and_clang",
    "test_runtime_bundle.py::test_it_builds_with_only_a_c_compiler_and_make",
    "test_spec_hash.py::test_another_folder_of_older_files_built_into_the_same_place_rebuilds",
    "test_spec_hash.py::test_make_lib_builds_an_absolute_gen_into_the_folder_of_its_spec",
    "test_codegen_build.py::test_two_specs_link_into_one_program_and_step_side_by_side_each_as_alone",
    "test_ctl_library.py::test_instances_stepping_interleaved_each_equal_their_run_alone",
    "test_dual_ur5.py::test_c_matches_the_reference",  # the dual UR5's C library (generated, built once)
    "test_dual_ur5.py::test_c_statuses_match_and_level2_keeps_level1",
    "test_dual_ur5.py::test_the_sequences_exercise_what_they_should",
}


def pytest_collection_modifyitems(items):
    for item in items:
        if item.path.name in SLOW or f"{item.path.name}::{item.originalname}" in SLOW:
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session")
def walkerx_spec():
    return robot_spec()


@pytest.fixture(scope="session")
def walkerx(walkerx_spec):
    return load(walkerx_spec)


@pytest.fixture(scope="session")
def controller_functions(walkerx):
    from codegen.control.stages import build
    from models.walkerx.controller import controller_spec

    return build(controller_spec(), walkerx)


@pytest.fixture(scope="session")
def grasp_q():
    """The grasp posture of the scene's keyframe (controller joint order) [rad]."""
    import mujoco

    from models.walkerx import generate

    mj = mujoco.MjModel.from_xml_path(str(generate.SCENE))
    key = mj.key("grasp")
    return np.array([key.qpos[mj.jnt_qposadr[mj.joint(n).id]] for n in generate.JOINT_NAMES])


@pytest.fixture(scope="session")
def fmus():
    """{2: build/fmu/WalkerXController.fmu, 3: ..._fmi3.fmu}, (re)built once per session (what
    `make fmu` does; objects are reused when up to date)."""
    from pathlib import Path

    from codegen.emit.fmu_build import build
    from models.walkerx.controller import controller_spec

    root = Path(__file__).resolve().parents[1]
    gen, build_dir = root / "generated" / "walkerx", root / "build"
    return build(controller_spec(), "WalkerXController", build_dir / "fmu", gen, build_dir / "osqp")


@pytest.fixture(scope="session")
def squeeze_wrench(walkerx, grasp_q):
    """F/T readings at the grasp of plates squeezing with F [N] and holding `mass` [kg] by
    friction: the box pushes each plate outwards (base +-y) and drags it down, through the
    contact point; expressed at the sensor origin in sensor axes."""
    placements = [
        [np.array(v) for v in walkerx.frame[f](grasp_q)]
        for f in ("left_ft", "left_contact", "right_ft", "right_contact")
    ]

    def wrench(F, mass):
        w = np.zeros((6, 2))
        for k, sign in enumerate((1.0, -1.0)):
            (p_s, R_s), (p_c, _) = placements[2 * k], placements[2 * k + 1]
            f = np.array([0.0, sign * F, -mass * 9.81 / 2])
            m = np.cross(p_c.ravel() - p_s.ravel(), f)
            w[:, k] = np.r_[R_s.T @ f, R_s.T @ m]
        return w

    return wrench
