# libFuzzer harnesses of the controller step and the runtime's UDP protocol (see README.md).
#   make -C runtime_c/fuzz                 -> build/fuzz/fuzz_ctl_step, build/fuzz/fuzz_packet
#   make -C runtime_c/fuzz selftest        -> the same built with -DFUZZ_SELFTEST (a planted
#                                             violation: they must fail, see tests/test_fuzz_smoke.py)
#   make -C runtime_c/fuzz run FUZZ_SECONDS=600   run both on the committed corpus (finds -> build/fuzz/corpus-*)
# Everything (our code, the generated code, OSQP) is built with coverage, ASan and UBSan; every
# runtime_c/*.c is compiled (globbed, so new controller files join without editing this file).
CC      := clang
ROOT    := ../..
GEN     ?= $(ROOT)/generated/walkerx
OSQP    ?= $(ROOT)/build/osqp
OUT     ?= $(ROOT)/build/fuzz
# the controller's sources (every *.c there, and its rt/): runtime_c/ unless told otherwise
CTL_DIR ?= ..
SAN     := -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
include $(CTL_DIR)/warnings.mk  # WARN, OSQP_FLAGS, CASADI_FLAGS: the policy of every build
CFLAGS  := -std=c99 -g -O1 $(SAN) $(WARN)
INC     := -I$(CTL_DIR) -I$(GEN) -I$(OSQP)/inc/public -I$(OSQP)/inc/private
# OSQP's linear algebra spends most of a tick in loops whose comparisons are loop bounds: tracing
# them for libFuzzer (trace-cmp) made ctl_step about 10x slower for no guidance; edge coverage
# and the sanitizers stay.
NO_CMP_TRACE := -fno-sanitize-coverage=trace-cmp

CTL_SRC  := $(wildcard $(CTL_DIR)/*.c)
GEN_SRC  := $(wildcard $(GEN)/*.c)
OSQP_SRC := $(wildcard $(OSQP)/src/*.c)
RT_SRC   := $(CTL_DIR)/rt/protocol.c $(CTL_DIR)/rt/safety.c $(CTL_DIR)/rt/config.c
LIB_OBJ  := $(patsubst %.c,$(OUT)/obj/ctl/%.o,$(notdir $(CTL_SRC))) \
            $(patsubst %.c,$(OUT)/obj/gen/%.o,$(notdir $(GEN_SRC))) \
            $(patsubst %.c,$(OUT)/obj/osqp/%.o,$(notdir $(OSQP_SRC)))
RT_OBJ   := $(patsubst %.c,$(OUT)/obj/rt/%.o,$(notdir $(RT_SRC)))
HDR      := $(wildcard $(CTL_DIR)/*.h) $(wildcard $(CTL_DIR)/rt/*.h) $(wildcard $(GEN)/*.h)
HARNESS  := fuzz_ctl_step fuzz_packet

# `make run`: FUZZ_SECONDS per harness, one after the other; extra libFuzzer flags in FUZZ_FLAGS
FUZZ_SECONDS ?= 600
FUZZ_FLAGS   ?=

# `make replay`: the ctl_step harness without libFuzzer or sanitizers, on a plain library (LIB,
# built from GEN), for replaying the corpus (fuzz_replay.c): $(OUT)/fuzz_ctl_step_replay
REPLAY_CC ?= cc
LIB       ?= $(ROOT)/build/runtime/libctl.a
REPLAY    := $(OUT)/fuzz_ctl_step_replay

.PHONY: all selftest run clean check-osqp replay
all: $(addprefix $(OUT)/,$(HARNESS))
selftest: $(addprefix $(OUT)/,$(addsuffix _selftest,$(HARNESS)))

check-osqp:
	@test -f $(OSQP)/VERSION || { echo "fuzz: $(OSQP) missing: run make lib first"; exit 1; }

$(OUT)/obj/ctl/%.o: $(CTL_DIR)/%.c $(HDR) | check-osqp
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(INC) -c $< -o $@
$(OUT)/obj/gen/%.o: $(GEN)/%.c $(HDR) | check-osqp
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(if $(findstring workspace,$<),$(OSQP_FLAGS)) $(if $(findstring _functions,$<),$(CASADI_FLAGS)) $(INC) -c $< -o $@
$(OUT)/obj/osqp/%.o: $(OSQP)/src/%.c $(HDR) | check-osqp
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(OSQP_FLAGS) $(NO_CMP_TRACE) $(INC) -c $< -o $@
# rt/ only for the runtime's modules and the harnesses (OSQP has a timing.h of its own)
$(OUT)/obj/rt/%.o: $(CTL_DIR)/rt/%.c $(HDR)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(INC) -I$(CTL_DIR)/rt -c $< -o $@
$(OUT)/obj/%.o: %.c fuzz_common.h $(HDR)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(INC) -I$(CTL_DIR)/rt -c $< -o $@
$(OUT)/obj/%_selftest.o: %.c fuzz_common.h $(HDR)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -DFUZZ_SELFTEST $(INC) -I$(CTL_DIR)/rt -c $< -o $@

$(OUT)/libctl_fuzz.a: $(LIB_OBJ)
	rm -f $@ && ar rcs $@ $(LIB_OBJ)

$(OUT)/fuzz_ctl_step: $(OUT)/obj/fuzz_ctl_step.o $(OUT)/libctl_fuzz.a
	$(CC) $(SAN) -o $@ $^ -lm
$(OUT)/fuzz_ctl_step_selftest: $(OUT)/obj/fuzz_ctl_step_selftest.o $(OUT)/libctl_fuzz.a
	$(CC) $(SAN) -o $@ $^ -lm
$(OUT)/fuzz_packet: $(OUT)/obj/fuzz_packet.o $(RT_OBJ) $(OUT)/libctl_fuzz.a
	$(CC) $(SAN) -o $@ $^ -lm
$(OUT)/fuzz_packet_selftest: $(OUT)/obj/fuzz_packet_selftest.o $(RT_OBJ) $(OUT)/libctl_fuzz.a
	$(CC) $(SAN) -o $@ $^ -lm

replay: $(REPLAY)
$(REPLAY): fuzz_replay.c fuzz_ctl_step.c fuzz_common.h $(HDR) $(LIB)
	@mkdir -p $(dir $@)
	$(REPLAY_CC) -std=c99 -O2 -D_DEFAULT_SOURCE $(WARN) -I$(CTL_DIR) -I$(GEN) -o $@ \
	  fuzz_replay.c fuzz_ctl_step.c $(LIB) -lm

# Each harness for FUZZ_SECONDS on build/fuzz/corpus-<name> (seeded from the committed corpus,
# which is only read; new finds stay in build/), crash reproducers as build/fuzz/crash-<name>-*,
# the whole log in build/fuzz/<harness>.log; prints the final coverage and executions.
SHELL := /bin/bash
run: all
	@set -o pipefail; for h in $(HARNESS); do \
	  n=$${h#fuzz_}; c=$(OUT)/corpus-$$n; mkdir -p $$c; \
	  echo "== $$h: $(FUZZ_SECONDS) s on $$c + corpus/$$n (log $(OUT)/$$h.log)"; \
	  if ! $(OUT)/$$h -max_total_time=$(FUZZ_SECONDS) -print_final_stats=1 -artifact_prefix=$(OUT)/crash-$$n- \
	      $(FUZZ_FLAGS) $$c corpus/$$n > $(OUT)/$$h.log 2>&1; then \
	    tail -n 40 $(OUT)/$$h.log; echo "== $$h FAILED (reproducer: $(OUT)/crash-$$n-*)"; exit 1; fi; \
	  grep -E '^#[0-9]+[[:space:]]+(INITED|DONE|pulse|NEW|REDUCE)' $(OUT)/$$h.log | tail -n 1; \
	  grep -E '^(Done|stat::number_of_executed_units|stat::average_exec_per_sec|stat::new_units_added)' $(OUT)/$$h.log; \
	done

clean:
	rm -rf $(OUT)
