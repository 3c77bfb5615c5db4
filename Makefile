# Thin entry points; the work is done by the Python modules they name.
# `make demo` and `make test` set everything up on a fresh machine (via `setup`).

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# ROBOT: a robot under models/ with a controller spec (models/$(ROBOT)/controller.py) and, for
# the simulation, a descriptor (models/$(ROBOT)/sim_robot.py); its generated code is generated/$(ROBOT).
ROBOT  := walkerx
SPEC   := models.$(ROBOT).robot:robot_spec
CTL    := models.$(ROBOT).controller:controller_spec
GEN    := generated/$(ROBOT)
FMU_NAME = $(shell $(PY) -m sim.robot $(ROBOT) fmu_name)
# another robot's campaign results go under results/<robot>/
RESULTS := results$(if $(filter walkerx,$(ROBOT)),,/$(ROBOT))
# every committed generated controller (make check-generated regenerates each)
GENERATED_ROBOTS := $(notdir $(patsubst %/manifest.json,%,$(wildcard generated/*/manifest.json)))
OSQP   := build/osqp
# Each generated controller builds into build/<its spec name>/ (GEN may be relative or absolute);
# build/runtime is a link to the default one's, the path the sim, the tests and deploy/ load.
DEFAULT_GEN := generated/walkerx
GEN_ABS     := $(abspath $(GEN))
SPEC_NAME   := $(patsubst %_config.h,%,$(notdir $(wildcard $(GEN_ABS)/*_config.h)))
SPEC_HASH    = $(shell sed -n 's/^.define CTL_SPEC_HASH "\([0-9a-f]*\)".*/\1/p' $(GEN_ABS)/*_config.h 2>/dev/null)
SPEC_OUT    := $(abspath build/$(SPEC_NAME))
LIB    := $(SPEC_OUT)/libctl.so
SUBMAKE = $(MAKE) -C runtime_c -j2 GEN=$(GEN_ABS) OSQP=$(abspath $(OSQP)) OUT=$(SPEC_OUT)
PLANT_LOOP := build/sim/libplant_loop.so
ROBOT_SERVER_C := build/sim/librobot_server.so
include runtime_c/warnings.mk  # WARN: the compiler warning policy of every C build
MUJOCO_DIR  = $(firstword $(wildcard $(VENV)/lib/python3*/site-packages/mujoco))

.PHONY: help setup demo test test-fast bench soak envelope-quick friction friction-wide envelope models check-models generate check-generated lib libs check-gen plant-loop robot-server-c fmu runtime bundle exporter fuzz lint format clean distclean

help:
	@sed -n 's/^## //p' $(MAKEFILE_LIST)

## setup            create .venv with the pinned dependencies, clang for the C build tests and valgrind for make bench (idempotent)
setup: $(STAMP)
$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null || { \
	  echo "setup: $(PYTHON) is not Python 3.11 (the pinned wheels need it): make setup PYTHON=python3.11"; exit 1; }
	@if [ -e $(VENV) ] && ! $(VENV)/bin/python -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then \
	  echo "setup: $(VENV) was made with another Python than 3.11 (or is broken): remove it (rm -rf $(VENV)) and rerun make setup"; \
	  exit 1; fi
	@command -v clang >/dev/null || { command -v apt-get >/dev/null && [ "$$(id -u)" = 0 ] && \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq clang >/dev/null); } || \
	  echo "setup: clang not found and not installable here; the clang build test will fail (install clang)"
	@command -v valgrind >/dev/null || { command -v apt-get >/dev/null && [ "$$(id -u)" = 0 ] && \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq valgrind >/dev/null); } || \
	  echo "setup: valgrind not found and not installable here; make bench reports its instruction counts as skipped"
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -e ".[dev,ray]"
	touch $(STAMP)

## demo             model summary; generate (if stale) and build the C; run optimized, push-both and pick-place with it (ROBOT=NAME: another robot's, into results/NAME/)
demo: setup models plant-loop
	$(PY) -m codegen.robot.summary $(SPEC)
	$(PY) -m codegen.emit.generate $(CTL) --out $(GEN) --check >/dev/null 2>&1 || $(MAKE) generate ROBOT=$(ROBOT)
	$(MAKE) lib ROBOT=$(ROBOT)
	$(PY) -m sim.demo --robot $(ROBOT)

## test             run the whole test suite (builds the C libraries first)
test: setup libs plant-loop robot-server-c runtime
	$(PY) -m pytest -q

## test-fast        the unit tests: the suite less those marked slow (C builds, closed loops, runtime sessions)
test-fast: setup libs plant-loop robot-server-c runtime
	$(PY) -m pytest -q -m "not slow"

## bench            time ctl_step (100k ticks, per block; paced as the runtime) against qpOASES, instruction counts, both qp_solver modes -> results/bench.json (OUT=bench/results.json: the committed numbers)
# bench/run.py writes bench/results.json: the committed file is kept aside and put back unless
# OUT names it, so a run on another machine does not rewrite the README's numbers by accident.
OUT ?= results/bench.json
bench: setup lib
	@mkdir -p $(dir $(OUT)) build
	@cp -p bench/results.json build/bench-committed.json
	@$(PY) bench/run.py; rc=$$?; \
	  if [ $$rc = 0 ] && [ "$(abspath $(OUT))" != "$(abspath bench/results.json)" ]; then cp bench/results.json $(OUT); fi; \
	  if [ "$(abspath $(OUT))" != "$(abspath bench/results.json)" ] || [ $$rc != 0 ]; then \
	    cp -p build/bench-committed.json bench/results.json; fi; \
	  [ $$rc = 0 ] && echo "bench: wrote $(OUT)"; exit $$rc

## soak             MINUTES (10) minutes of push-both with a random seeded schedule through ctl_runtime and the robot server on the wall clock (CLOCK=lockstep: lock-step) -> results/soak.json
MINUTES ?= 10
CLOCK   ?= wall
soak: setup lib runtime plant-loop robot-server-c
	$(PY) -m sim.soak --minutes $(MINUTES) --out results --mode $(if $(filter lockstep lock-step,$(CLOCK)),lockstep,free)

## envelope-quick   the 28-run campaign campaigns/envelope-quick.toml on 2 workers (a few minutes) -> results/envelope-quick/
envelope-quick: setup lib
	rm -rf $(RESULTS)/envelope-quick
	$(PY) -m sim sweep envelope-quick --robot $(ROBOT) --workers 2 --out $(RESULTS)/envelope-quick

## friction         the friction-estimate campaign campaigns/friction.toml on 2 workers (a few minutes) -> results/friction/
friction: setup lib
	rm -rf $(RESULTS)/friction
	$(PY) -m sim sweep friction --robot $(ROBOT) --workers 2 --out $(RESULTS)/friction

## friction-wide    the friction estimate on the seeds friction.toml does not use (campaigns/friction-wide.toml, 144 runs, about 2 minutes) -> results/friction-wide/
friction-wide: setup lib
	rm -rf $(RESULTS)/friction-wide
	$(PY) -m sim sweep friction-wide --robot $(ROBOT) --workers 2 --out $(RESULTS)/friction-wide

## envelope         the 500-run envelope campaign (campaigns/envelope.toml) on 2 workers -> results/envelope/; RESUME=1 keeps its rows
envelope: setup lib
	$(if $(RESUME),,rm -rf $(RESULTS)/envelope)
	$(PY) -m sim sweep envelope --robot $(ROBOT) --workers 2 --out $(RESULTS)/envelope $(if $(RESUME),--resume)

## models           rewrite models/walkerx/walkerx.urdf and walkerx_scene.xml from their source
models: setup
	$(PY) -m models.walkerx.generate

## check-models     fail if the committed model files differ from what their source writes
check-models: setup
	$(PY) -m models.walkerx.generate --check

## generate         spec -> generated/$(ROBOT)/ (CasADi C, the OSQP workspaces, config, manifest; ROBOT=walkerx); the protocol table -> runtime_c/rt/protocol_layout.h and README.md's packet tables
generate: setup
	$(PY) -m codegen.emit.generate $(CTL) --out $(GEN)
	$(PY) -m codegen.emit.protocol_code

## check-generated  fail if any committed generated file (every generated/<robot>/, the protocol's layout and README tables) differs from a fresh generation
check-generated: check-models
	$(PY) -m codegen.emit.protocol_code --check
	@set -e; for r in $(GENERATED_ROBOTS); do \
	  echo "check-generated: generated/$$r"; \
	  $(PY) -m codegen.emit.generate models.$$r.controller:controller_spec --out generated/$$r --check; done

## lib              build the C controller of GEN (generated/$(ROBOT)) -> build/<spec name>/libctl.{a,so}
# Always handed to runtime_c/Makefile, whose rules (and its stamp of GEN's path and spec) decide
# what is stale; the library is then checked to carry GEN's spec hash, or removed.
lib: check-gen $(OSQP)/VERSION
	$(SUBMAKE)
	@grep -q "$(SPEC_HASH)" $(LIB) || { echo "lib: $(LIB) does not carry spec $(SPEC_HASH) of $(GEN): removed"; \
	  rm -f $(LIB) $(SPEC_OUT)/libctl.a; exit 1; }
	@$(LINK_DEFAULT)
	@echo "lib: $(LIB) (spec $(SPEC_NAME) $$(echo $(SPEC_HASH) | cut -c1-16))"
## libs             the C controller of every committed generated/<robot>/ (make lib ROBOT=<robot> each)
libs: check-gen $(OSQP)/VERSION
	@set -e; for r in $(GENERATED_ROBOTS); do $(MAKE) -s lib ROBOT=$$r; done
check-gen:
	@test -n "$(SPEC_NAME)" -a -n "$(SPEC_HASH)" || { echo "lib: $(GEN) holds no generated controller \
	  (no *_config.h with CTL_SPEC_HASH): run \`make generate\` or pass GEN=<a generated folder>"; exit 1; }
# build/runtime -> build/<default spec>/ (replacing a folder of the old fixed layout), only when
# the default spec is the one built: build/runtime always holds the library of DEFAULT_GEN.
LINK_DEFAULT = $(if $(filter $(GEN_ABS),$(abspath $(DEFAULT_GEN))), \
  { [ -L build/runtime ] || rm -rf build/runtime; ln -sfn $(SPEC_NAME) build/runtime; })
$(OSQP)/VERSION: $(STAMP)
	$(PY) -m codegen.emit.osqp_sources $(OSQP)

## plant-loop       the sim's closed loop in C around MuJoCo's library from the wheel -> build/sim/libplant_loop.so
plant-loop: $(PLANT_LOOP)
$(PLANT_LOOP): sim/plant_loop/plant_loop.c
	@test -n "$(MUJOCO_DIR)" || { echo "plant-loop: no mujoco wheel in $(VENV): run make setup"; exit 1; }
	@mkdir -p $(dir $@)
	$(CC) -std=c99 -D_POSIX_C_SOURCE=200809L -O2 -ffp-contract=off $(WARN) -fPIC -shared \
	  -I$(MUJOCO_DIR)/include -o $@ $< -L$(MUJOCO_DIR) -l:$(notdir $(wildcard $(MUJOCO_DIR)/libmujoco.so.*)) \
	  -Wl,-rpath,$(abspath $(MUJOCO_DIR)) -lm

## robot-server-c   the robot server's wall-clock tick in C (sim/robot_server_c) -> build/sim/librobot_server.so
robot-server-c: $(ROBOT_SERVER_C)
# the packets and their codecs: protocol_layout.h (CTL_N, CtlInput from GEN: every robot the
# simulation runs has 2 x 7 joints and the same input blocks)
$(ROBOT_SERVER_C): sim/robot_server_c/robot_server.c runtime_c/rt/protocol_layout.h runtime_c/rt/wire.h $(wildcard $(GEN)/*.h)
	@mkdir -p $(dir $@)
	$(CC) -std=c99 -O2 $(WARN) -fPIC -shared -Iruntime_c/rt -Iruntime_c -I$(GEN) -o $@ $< -lm

## fmu              FMI 2.0 and 3.0 Co-Simulation FMUs of the controller -> build/fmu/WalkerXController{,_fmi3}.fmu (ROBOT=NAME: its descriptor's fmu_name)
fmu: $(OSQP)/VERSION
	$(PY) -m codegen.emit.fmu_build $(CTL) --name $(FMU_NAME) --out build/fmu --osqp $(OSQP)

## runtime          build the 1 kHz controller process of GEN -> build/<spec name>/ctl_runtime (runtime_c/rt/: loop, UDP, safety)
runtime: lib
	$(SUBMAKE) runtime

## bundle           deploy tarball for the robot PC (C sources, OSQP, README, build script) -> build/$(ROBOT)-runtime.tar.gz
bundle: runtime
	$(PY) -m deploy.bundle --robot $(ROBOT) --out build/$(ROBOT)-runtime.tar.gz

## exporter         build the C++ robot-layer exporter (cached under build/exporter)
exporter: setup
	$(PY) -m codegen.robot.exporter --build

## fuzz             libFuzzer+ASan+UBSan on ctl_step and the UDP protocol, FUZZ_SECONDS (600) each (runtime_c/fuzz/)
FUZZ_SECONDS ?= 600
fuzz: $(OSQP)/VERSION
	$(MAKE) -C runtime_c/fuzz -j2 all
	$(MAKE) -C runtime_c/fuzz run FUZZ_SECONDS=$(FUZZ_SECONDS)

## lint             ruff check and format check
lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

## format           ruff format and autofix
format: setup
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

## clean            remove build outputs and results/; keeps .venv and the exporter caches (build/exporter, build/robot: 100 s to rebuild)
clean:
	@mkdir -p build
	find build -mindepth 1 -maxdepth 1 ! -name exporter ! -name robot -exec rm -rf {} +
	rm -rf results

## distclean        clean, and the exporter caches too (keeps .venv)
distclean: clean
	rm -rf build
