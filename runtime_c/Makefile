# Builds the controller from generated/ + runtime_c/ + OSQP's embedded sources alone: no Python.
#   make -C runtime_c GEN=../generated/walkerx OSQP=../build/osqp OUT=../build/runtime
# Products: $(OUT)/libctl.a, $(OUT)/libctl.so (the shared library sim/ and the tests load).
CC      ?= cc
GEN     ?= ../generated/walkerx
OSQP    ?= ../build/osqp
OUT     ?= ../build/runtime
OPT     ?= -O3  # measured: ctl_step median 10.8 us vs 12.1 us at -O2 (make bench), no fast-math
include $(dir $(lastword $(MAKEFILE_LIST)))warnings.mk  # WARN, OSQP_FLAGS, CASADI_FLAGS
CFLAGS  += -std=c99 $(OPT) -fPIC $(WARN)
INC     := -I. -I$(GEN) -I$(OSQP)/inc/public -I$(OSQP)/inc/private

CTL_SRC  := $(wildcard *.c)
GEN_SRC  := $(wildcard $(GEN)/*.c)
OSQP_SRC := $(wildcard $(OSQP)/src/*.c)
OBJ := $(patsubst %.c,$(OUT)/ctl/%.o,$(notdir $(CTL_SRC))) \
       $(patsubst %.c,$(OUT)/gen/%.o,$(notdir $(GEN_SRC))) \
       $(patsubst %.c,$(OUT)/osqp/%.o,$(notdir $(OSQP_SRC)))
# Every object depends on a stamp naming the generated folder it was built from (its path and
# spec hash), rewritten (as the Makefile is read) only when that changes: another GEN built into
# the same OUT rebuilds everything, even when its files are older than the objects (a copy, a
# checkout). cat, echo and sed only, as for RT_STAMP below.
GEN_ID    := $(abspath $(GEN)) $(shell sed -n 's/^.define CTL_SPEC_HASH "\([0-9a-f]*\)".*/\1/p' $(GEN)/*_config.h 2>/dev/null)
GEN_STAMP := $(OUT)/gen-source
ifneq ($(strip $(GEN_ID)),$(strip $(shell cat $(GEN_STAMP) 2>/dev/null)))
$(shell mkdir -p $(dir $(GEN_STAMP)) && echo '$(GEN_ID)' > $(GEN_STAMP))
endif
HDR := $(wildcard *.h) $(wildcard $(GEN)/*.h) $(GEN_STAMP)

# A recipe that fails removes its half-written target: no old library survives a failed link.
.DELETE_ON_ERROR:
.PHONY: all clean
all: $(OUT)/libctl.a $(OUT)/libctl.so

$(OUT)/ctl/%.o: %.c $(HDR)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(INC) -c $< -o $@
# Code we do not write keeps WARN less the warnings its generators trigger by design (warnings.mk);
# our own code (ctl.c, qp_dual.c, rt/) gets no exception.
$(OUT)/gen/%.o: $(GEN)/%.c $(HDR)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(if $(findstring workspace,$<),$(OSQP_FLAGS)) $(if $(findstring _functions,$<),$(CASADI_FLAGS)) $(INC) -c $< -o $@
$(OUT)/osqp/%.o: $(OSQP)/src/%.c $(HDR)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(OSQP_FLAGS) $(INC) -c $< -o $@

$(OUT)/libctl.a: $(OBJ)
	rm -f $@ && ar rcs $@ $(OBJ)
$(OUT)/libctl.so: $(OBJ)
	$(CC) -shared -o $@ $(OBJ) -lm

# The 1 kHz runtime process (rt/, see rt/README.md): make -C runtime_c runtime ... ->
# $(OUT)/ctl_runtime, and $(OUT)/libctl_rt.so (the rt modules as a library, for the tests).
# RT_ALLOW_NETWORK=1 lets it bind and send beyond the loopback addresses (the robot's network).
RT_SRC  := $(wildcard rt/*.c)
RT_OBJ  := $(patsubst rt/%.c,$(OUT)/rt/%.o,$(RT_SRC))
RT_DEFS := $(if $(filter 1,$(RT_ALLOW_NETWORK)),-DRT_ALLOW_NETWORK)
# The rt objects depend on a stamp holding the flags they were compiled with, rewritten (here, as
# the Makefile is read) only when those change: `make RT_ALLOW_NETWORK=1` after a plain `make`
# rebuilds instead of saying "up to date". cat and echo only: the robot PC's bundle has no cmp.
RT_FLAGS := $(strip $(CC) $(CFLAGS) $(RT_DEFS))
RT_STAMP := $(OUT)/rt/build-flags
ifneq ($(RT_FLAGS),$(strip $(shell cat $(RT_STAMP) 2>/dev/null)))
$(shell mkdir -p $(dir $(RT_STAMP)) && echo '$(RT_FLAGS)' > $(RT_STAMP))
endif
.PHONY: runtime
runtime: $(OUT)/ctl_runtime $(OUT)/libctl_rt.so
$(OUT)/rt/%.o: rt/%.c $(HDR) $(wildcard rt/*.h) $(RT_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(RT_DEFS) $(INC) -Irt -c $< -o $@
$(OUT)/ctl_runtime: $(RT_OBJ) $(OUT)/libctl.a
	$(CC) -o $@ $(RT_OBJ) $(OUT)/libctl.a -lpthread -lm
$(OUT)/libctl_rt.so: $(filter-out $(OUT)/rt/main.o,$(RT_OBJ)) $(OBJ)
	$(CC) -shared -o $@ $^ -lpthread -lm

clean:
	rm -rf $(OUT)
