# fivebar-fmi: build the FMUs from C, run the scenarios, run the tests.
# Every target works on a fresh clone: the virtual environment is made here.

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
BUILD  := build
CC     ?= cc

UNAME_S := $(shell uname -s)
ifeq ($(UNAME_S),Darwin)
  FMI_PLATFORM := darwin64
  SHLIB := dylib
else
  FMI_PLATFORM := linux64
  SHLIB := so
endif

WARN    := -Wall -Wextra -Werror -pedantic -Wshadow -Wstrict-prototypes -Wmissing-prototypes
CFLAGS  ?= -O2 -g
ALL_CFLAGS := -std=c11 $(WARN) $(CFLAGS) -Icommon_src -I$(BUILD)/fmi-headers
LDLIBS  := -lm

# The shared sources each FMU is compiled from: the FMI layer, the mechanism model, the
# integrator (plants), the outer loop (controllers) and the small solver.
FiveBarPlant_COMMON        := fmu.c mechanism.c linalg.c ode.c
FiveBarController_COMMON   := fmu.c mechanism.c linalg.c outer_loop.c
RRRSerialPlant_COMMON      := fmu.c rrr.c ode.c
RRRSerialController_COMMON := fmu.c rrr.c linalg.c outer_loop.c
COMMON_HDR := $(wildcard common_src/*.h)
VENV_STAMP := $(VENV)/.installed

.PHONY: all fmus freeswing timedomain sweep design montecarlo rrr reproduce update-reference test lint bench clean distclean venv

all: reproduce

venv: $(VENV_STAMP)

$(VENV_STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test]"
	touch $@

# The FMI 2.0 headers are the ones shipped with the installed fmpy.
$(BUILD)/fmi-headers/.stamp: $(VENV_STAMP)
	mkdir -p $(dir $@)
	cp "$$($(PY) -c 'import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), "c-code"))')"/fmi2*.h $(dir $@)
	touch $@

HEADERS := $(BUILD)/fmi-headers/.stamp $(COMMON_HDR)

# --- the FMUs: one rule set per model ------------------------------------------
# $(call fmu_rules,MODEL_IDENTIFIER,SOURCE_DIR); MODEL_IDENTIFIER_COMMON lists its shared sources.
# The FMU holds modelDescription.xml (with the <SourceFiles> list), the binary, sources/
# (every .c and .h it is compiled from, flat, for `fmpy compile` and other importers),
# documentation/index.html (md_gen --html, with SOURCE_DIR/about.html) and model.png.
define fmu_rules
$(1)_DIR := $(BUILD)/$(1)
$(1)_BIN := $$($(1)_DIR)/binaries/$(FMI_PLATFORM)/$(1).$(SHLIB)
$(1)_SRC := $(addprefix common_src/,$($(1)_COMMON)) $(wildcard $(2)/*.c)
$(1)_PACKAGED := $$($(1)_DIR)/modelDescription.xml $$($(1)_DIR)/documentation/index.html \
	$$($(1)_DIR)/model.png $$($(1)_DIR)/sources.stamp

$$($(1)_BIN): $$($(1)_SRC) $(HEADERS)
	mkdir -p $$(dir $$@)
	$(CC) $(ALL_CFLAGS) -fPIC -fvisibility=hidden -shared $$($(1)_SRC) $(LDLIBS) -o $$@

$(BUILD)/md_gen_$(1): common_src/md_gen.c $$($(1)_SRC) $(HEADERS)
	$(CC) $(ALL_CFLAGS) common_src/md_gen.c $$($(1)_SRC) $(LDLIBS) -o $$@

$$($(1)_DIR)/modelDescription.xml: $(BUILD)/md_gen_$(1)
	mkdir -p $$(dir $$@)
	$(BUILD)/md_gen_$(1) $$(notdir $$($(1)_SRC)) > $$@.tmp && mv $$@.tmp $$@

$$($(1)_DIR)/documentation/index.html: $(BUILD)/md_gen_$(1) $(2)/about.html
	mkdir -p $$(dir $$@)
	$(BUILD)/md_gen_$(1) --html $(2)/about.html > $$@.tmp && mv $$@.tmp $$@

$$($(1)_DIR)/model.png: tools/fmu_icon.py $(VENV_STAMP)
	mkdir -p $$(dir $$@)
	$(PY) tools/fmu_icon.py $(1) $$@

$$($(1)_DIR)/sources.stamp: $(COMMON_HDR) $$($(1)_SRC) $(wildcard $(2)/*.h)
	rm -rf $$($(1)_DIR)/sources
	mkdir -p $$($(1)_DIR)/sources
	cp $$^ $$($(1)_DIR)/sources/
	touch $$@

fmus/$(1).fmu: $$($(1)_BIN) $$($(1)_PACKAGED)
	mkdir -p fmus
	rm -f $$@
	cd $$($(1)_DIR) && $(abspath $(PY)) -m zipfile -c $$(abspath $$@) modelDescription.xml \
		model.png binaries sources documentation
endef

$(eval $(call fmu_rules,FiveBarPlant,plant_src))
$(eval $(call fmu_rules,FiveBarController,controller_src))
$(eval $(call fmu_rules,RRRSerialPlant,rrr_plant_src))
$(eval $(call fmu_rules,RRRSerialController,rrr_controller_src))
FMUS := fmus/FiveBarPlant.fmu fmus/FiveBarController.fmu fmus/RRRSerialPlant.fmu \
	fmus/RRRSerialController.fmu

# The closed loop as one SSP 1.0 file: both FMUs, the six connections, the thesis scenario.
fmus/FiveBarClosedLoop.ssp: fmus/FiveBarPlant.fmu fmus/FiveBarController.fmu tools/make_ssp.py \
		orchestration/data/table4.csv
	$(PY) tools/make_ssp.py --plant fmus/FiveBarPlant.fmu --controller fmus/FiveBarController.fmu --out $@

# ... and as one FMI 2.0 FMU (fmpy's container FMU; not part of `make fmus`).
fmus/FiveBarClosedLoop.fmu: fmus/FiveBarClosedLoop.ssp tools/make_container.py
	$(PY) tools/make_container.py fmus/FiveBarClosedLoop.ssp $@

# --- the mechanism model as a plain library, for tests and analyses ---------
MECH_LIB := $(BUILD)/libfivebar_mechanism.$(SHLIB)

$(MECH_LIB): common_src/mechanism.c common_src/linalg.c common_src/mechanism.h common_src/linalg.h
	mkdir -p $(BUILD)
	$(CC) $(ALL_CFLAGS) -DFIVEBAR_EXPORT_INTERNALS -fPIC -shared common_src/mechanism.c \
		common_src/linalg.c $(LDLIBS) -o $@

RRR_LIB := $(BUILD)/librrr_mechanism.$(SHLIB)

$(RRR_LIB): common_src/rrr.c common_src/rrr.h
	mkdir -p $(BUILD)
	$(CC) $(ALL_CFLAGS) -DFIVEBAR_EXPORT_INTERNALS -fPIC -shared common_src/rrr.c $(LDLIBS) -o $@

# --- the master's native inner loop (loaded with ctypes by orchestration.master) ---
COSIM_LIB := $(BUILD)/libfivebar_cosim.$(SHLIB)

$(COSIM_LIB): master_src/cosim_loop.c $(BUILD)/fmi-headers/.stamp
	mkdir -p $(BUILD)
	$(CC) $(ALL_CFLAGS) -fPIC -fvisibility=hidden -shared master_src/cosim_loop.c $(LDLIBS) -o $@

fmus: $(FMUS) fmus/FiveBarClosedLoop.ssp $(MECH_LIB) $(RRR_LIB) $(COSIM_LIB)

# --- scenarios ---------------------------------------------------------------
freeswing: fmus
	$(PY) -m orchestration freeswing --out results/freeswing

# Options: make timedomain SAMPLE=11 FREQS=1,2,4 ; make sweep CONFIG=closed_loop JOBS=2
# ENGINE=dask runs the sweep-like scenarios on Dask (a LocalCluster of JOBS workers, or the
# cluster at SCHEDULER=tcp://host:8786).
SAMPLE ?= 11
FREQS  ?=
CONFIG ?= fl_feedforward
JOBS   ?=
ENGINE ?=
SCHEDULER ?=
ENGINE_ARGS = $(if $(ENGINE),--engine $(ENGINE)) $(if $(SCHEDULER),--scheduler $(SCHEDULER))

timedomain: fmus
	$(PY) -m orchestration timedomain --sample $(SAMPLE) $(if $(FREQS),--freqs $(FREQS))

sweep: fmus
	$(PY) -m orchestration sweep --config $(CONFIG) $(if $(FREQS),--freqs $(FREQS)) $(if $(JOBS),--jobs $(JOBS)) $(ENGINE_ARGS)

design: fmus
	$(PY) -m orchestration design $(if $(JOBS),--jobs $(JOBS)) $(ENGINE_ARGS)

# Monte Carlo over the parameter box (results/montecarlo/<METHOD>-seed<SEED>/):
# make montecarlo N=1000 FREQS=2,4,8,16 METHOD=lhs|sobol ENGINE=dask
N      ?= 1000
METHOD ?= lhs
SEED   ?= 0
montecarlo: fmus
	$(PY) -m orchestration montecarlo --n $(N) --method $(METHOD) --seed $(SEED) $(if $(FREQS),--freqs $(FREQS)) $(if $(JOBS),--jobs $(JOBS)) $(ENGINE_ARGS)

# The RRR arm of section 4.1 (Figs 11-12): results/rrr/.  Options: make rrr FREQS=0.5,1,2
rrr: fmus
	$(PY) -m orchestration rrr $(if $(FREQS),--freqs $(FREQS)) $(ENGINE_ARGS)

# The whole study and its report (results/report/index.html); QUICK=1 for a first look.
reproduce: fmus
	$(PY) -m orchestration reproduce $(if $(QUICK),--quick) $(if $(JOBS),--jobs $(JOBS)) $(ENGINE_ARGS)

# Regenerate tests/reference/ after a deliberate change of the model or the controller.
update-reference: fmus
	$(PY) -m orchestration.reference update

# --- benchmarks --------------------------------------------------------------
$(BUILD)/bench_plant_freeswing: bench/plant_freeswing.c bench/bench_util.h bench/host_util.h $(FiveBarPlant_SRC) $(HEADERS)
	$(CC) $(ALL_CFLAGS) -O3 bench/plant_freeswing.c $(FiveBarPlant_SRC) $(LDLIBS) -o $@

$(BUILD)/bench_controller_step: bench/controller_step.c bench/bench_util.h bench/host_util.h $(FiveBarController_SRC) $(HEADERS)
	$(CC) $(ALL_CFLAGS) -O3 bench/controller_step.c $(FiveBarController_SRC) $(LDLIBS) -o $@

$(BUILD)/bench_closed_loop: bench/closed_loop.c bench/fmu_dlopen.h bench/host_util.h $(HEADERS)
	$(CC) $(ALL_CFLAGS) -O2 bench/closed_loop.c -ldl $(LDLIBS) -o $@

bench: fmus $(BUILD)/bench_plant_freeswing $(BUILD)/bench_controller_step $(BUILD)/bench_closed_loop
	$(BUILD)/bench_plant_freeswing 20
	$(BUILD)/bench_controller_step 20
	$(PY) -m orchestration.bench

# --- tests -------------------------------------------------------------------
test: fmus $(BUILD)/fmu_check
	$(PY) -m ruff check orchestration tests tools
	$(PY) -m pytest -q

lint: venv
	$(PY) -m ruff check orchestration tests tools

clean:
	rm -rf $(BUILD) fmus/*.fmu fmus/*.ssp results

distclean: clean
	rm -rf $(VENV)

# --- hardening (issue 8): sanitizers, valgrind, fuzzing, soak -------------------------
# The native check harness (tests/native/fmu_check.c): a closed loop over the FMU binaries,
# FMU-state round trips, illegal calls, reset, and a count of the FMUs' allocations.
$(BUILD)/fmu_check: tests/native/fmu_check.c bench/fmu_dlopen.h bench/host_util.h $(BUILD)/fmi-headers/.stamp
	$(CC) $(ALL_CFLAGS) -Ibench tests/native/fmu_check.c -ldl $(LDLIBS) -o $@

# make sanitize: both FMUs built from the same sources with AddressSanitizer and
# UndefinedBehaviorSanitizer into build/sanitize/ (FMUs in build/sanitize/fmus/), and the FMU
# tests run on them (FIVEBAR_FMU_DIR).  Python is not instrumented, so libasan is preloaded
# (with libstdc++, whose __cxa_throw ASan intercepts: C++ extensions such as matplotlib's
# throw during import); detect_leaks=0 because the interpreter itself leaks at exit
# (valgrind checks the FMUs' leaks, `make valgrind`).
SAN_BUILD  := $(BUILD)/sanitize
SAN_FLAGS  := -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all
SAN_CFLAGS := -std=c11 $(WARN) $(CFLAGS) $(SAN_FLAGS) -Icommon_src -I$(BUILD)/fmi-headers
SAN_ENV     = LD_PRELOAD="$$($(CC) -print-file-name=libasan.so) $$($(CC) -print-file-name=libstdc++.so)" \
	ASAN_OPTIONS=detect_leaks=0:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1 \
	UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 FIVEBAR_FMU_DIR=$(abspath $(SAN_BUILD)/fmus)
SAN_TESTS  := tests/test_plant_fmu.py tests/test_controller_fmu.py tests/test_fuzz.py \
	tests/test_bad_inputs.py tests/test_concurrency.py tests/test_determinism.py \
	tests/test_memory.py tests/test_rrr_plant.py tests/test_rrr_controller.py

define san_rules
$(SAN_BUILD)/$(1)/binaries/$(FMI_PLATFORM)/$(1).$(SHLIB): $$($(1)_SRC) $(HEADERS)
	mkdir -p $$(dir $$@)
	$(CC) $(SAN_CFLAGS) -fPIC -fvisibility=hidden -shared $$($(1)_SRC) $(LDLIBS) -o $$@

$(SAN_BUILD)/fmus/$(1).fmu: $(SAN_BUILD)/$(1)/binaries/$(FMI_PLATFORM)/$(1).$(SHLIB) $$($(1)_PACKAGED)
	mkdir -p $$(dir $$@)
	rm -rf $(SAN_BUILD)/$(1)/sources $(SAN_BUILD)/$(1)/documentation $$@
	cp -r $$($(1)_DIR)/modelDescription.xml $$($(1)_DIR)/model.png $$($(1)_DIR)/sources \
		$$($(1)_DIR)/documentation $(SAN_BUILD)/$(1)/
	cd $(SAN_BUILD)/$(1) && $(abspath $(PY)) -m zipfile -c $$(abspath $$@) modelDescription.xml \
		model.png binaries sources documentation
endef

$(eval $(call san_rules,FiveBarPlant))
$(eval $(call san_rules,FiveBarController))
$(eval $(call san_rules,RRRSerialPlant))
$(eval $(call san_rules,RRRSerialController))

$(SAN_BUILD)/fmu_check: tests/native/fmu_check.c bench/fmu_dlopen.h bench/host_util.h $(BUILD)/fmi-headers/.stamp
	mkdir -p $(dir $@)
	$(CC) $(SAN_CFLAGS) -Ibench tests/native/fmu_check.c -ldl $(LDLIBS) -o $@

sanitize-fmus: $(addprefix $(SAN_BUILD)/,$(FMUS)) $(SAN_BUILD)/fmu_check

sanitize: fmus sanitize-fmus
	$(SAN_ENV) FIVEBAR_FMU_CHECK=$(abspath $(SAN_BUILD)/fmu_check) \
		$(PY) -m pytest -q -p no:cacheprovider $(SAN_TESTS)

# make valgrind: a closed loop of 10 simulated seconds (and state round trips, illegal
# calls, reset) under valgrind memcheck: 0 errors, 0 bytes lost after fmi2FreeInstance.
valgrind: fmus $(BUILD)/fmu_check
	$(PY) -m pytest -q -p no:cacheprovider tests/test_memory.py

# make fuzz: the fuzzed FMI call sequences of tests/test_fuzz.py with many more examples
# (FUZZ_EXAMPLES per FMU and property; CI runs 200).
FUZZ_EXAMPLES ?= 20000
fuzz: fmus
	FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) $(PY) -m pytest -q -p no:cacheprovider tests/test_fuzz.py -s

# make bad-inputs: regenerate docs/bad_inputs.md (the bad-input specification).
bad-inputs: fmus
	$(PY) tests/bad_inputs.py --write docs/bad_inputs.md

# make soak: one hour of simulated closed loop through the master (by hand, not in CI);
# figures in results/soak/.
SOAK_SECONDS ?= 3600
soak: fmus
	$(PY) tools/soak.py --seconds $(SOAK_SECONDS) --out results/soak

.PHONY: sanitize sanitize-fmus valgrind fuzz bad-inputs soak
