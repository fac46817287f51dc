# rins — build, test, run and benchmark.
#
#   make run     the paper's 24 h experiment on defaults (results in out/)
#   make test    lint, then every test (C unit tests with gcc and clang, portability check, sanitizer
#                build, a short fuzz run, MCU cross-build, Python)
#   make all     firmware virtual target + SIL shared library
#   make fuzz    the libFuzzer targets, FUZZ_SECONDS each (default 60; tests/fuzz)
#   make bench   benchmarks, one name=value per line
#   make lint    ruff, mypy (host/) and the clang-format check, pinned in requirements.txt
#   make mcu     the firmware image for the Cortex-M7 board (QEMU mps2-an500): flash, RAM, per module
#   make clean   remove build/ and out/   (make distclean also removes .venv)
#
# Set-up is automatic: missing Debian packages are installed with apt-get
# when running as root (tools/ensure-deps.sh says which), the Python venv is
# made from requirements.txt.  Generated code goes to build/, never to git.

SHELL := /bin/bash
.DEFAULT_GOAL := all
.DELETE_ON_ERROR:
# Keep intermediate objects (sanitizer build, generated sources) between runs.
.SECONDARY:

PYTHON ?= python3
VENV ?= .venv
VPY := $(VENV)/bin/python
BUILD ?= build
OUT ?= out

CC := gcc
# clang is the second supported compiler: make test builds and runs the C
# tests with it too (same flags), and it builds the fuzz targets.
CLANG := clang-14
ARM_CC := arm-none-eabi-gcc

WARNINGS := -std=c99 -Wall -Wextra -Werror -pedantic -Wconversion -Wshadow -Wdouble-promotion \
            -Wstrict-prototypes -Wmissing-prototypes -Wcast-qual -Wundef -Wcast-align
# No -ffast-math: the core must give the same bits in the SIL library, the
# firmware and the tests.  -ffp-contract=off keeps FMA contraction from
# making builds for different CPUs differ.
OPT := -O2 -ffp-contract=off -fno-math-errno
INCLUDES := -Ifirmware/include
# float-cast-overflow: gcc's -fsanitize=undefined leaves out the float ->
# integer conversions out of range (undefined behaviour all the same).
SAN := -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all -fno-omit-frame-pointer

# Three layers, three object groups (docs/firmware.md):
#   CORE            navigation and estimation, libm only (firmware/src/core)
#   APP             the portable application: CAN frames in, frames and
#                   MAVLink bytes out; no sockets, files or clocks
#                   (firmware/src/app, with the cantools-generated DBC code)
#   PLATFORM_LINUX  the Linux virtual target's I/O: CAN link, MAVLink UDP,
#                   config file, main loop (firmware/src/platform/linux)
# Objects mirror the source tree: firmware/src/X.c -> $(BUILD)/obj/X.o
# (sanitizer build: $(BUILD)/san/obj/X.o; Cortex-M7: $(BUILD)/mcu/X.o).
LINUX_DIR := firmware/src/platform/linux
MPS2_DIR := firmware/src/platform/mps2

CORE_SRC := $(wildcard firmware/src/core/*.c)
CORE_HDR := $(wildcard firmware/include/rins/*.h firmware/src/core/*.h)
APP_SRC := $(wildcard firmware/src/app/*.c)
APP_HDR := $(wildcard firmware/src/app/*.h)
# main.c is the program; the rest is a library the C tests can link too.
PLATFORM_LINUX_SRC := $(filter-out $(LINUX_DIR)/main.c,$(wildcard $(LINUX_DIR)/*.c))
PLATFORM_LINUX_HDR := $(wildcard $(LINUX_DIR)/*.h)

obj_of = $(patsubst firmware/src/%.c,$(1)/%.o,$(2))
CORE_OBJ := $(call obj_of,$(BUILD)/obj,$(CORE_SRC))
CORE_OBJ_SAN := $(call obj_of,$(BUILD)/san/obj,$(CORE_SRC))
APP_OBJ := $(call obj_of,$(BUILD)/obj,$(APP_SRC)) $(BUILD)/obj/gen/rins_can_db.o
APP_OBJ_SAN := $(call obj_of,$(BUILD)/san/obj,$(APP_SRC)) $(BUILD)/san/obj/gen/rins_can_db.o
PLATFORM_LINUX_OBJ := $(call obj_of,$(BUILD)/obj,$(PLATFORM_LINUX_SRC))
PLATFORM_LINUX_OBJ_SAN := $(call obj_of,$(BUILD)/san/obj,$(PLATFORM_LINUX_SRC))
C_TESTS := $(patsubst tests/c/%.c,%,$(wildcard tests/c/test_*.c))

# Generated at build time, never committed: CAN pack/unpack from the DBC by
# cantools, MAVLink C headers from pymavlink's common.xml by mavgen.
GEN := $(BUILD)/gen
DBC := firmware/can/rins.dbc
CAN_GEN_C := $(GEN)/can/rins_can_db.c
CAN_GEN_H := $(GEN)/can/rins_can_db.h
MAVLINK_STAMP := $(GEN)/mavlink/.stamp

# What each layer may see: the core only its own headers; the app also the
# generated code; the platform also the app.
CORE_INCLUDES := $(INCLUDES)
APP_INCLUDES := $(INCLUDES) -Ifirmware/src/app -I$(GEN)/can -isystem $(GEN)/mavlink
PLATFORM_LINUX_INCLUDES := $(APP_INCLUDES) -I$(LINUX_DIR)

$(BUILD)/obj/core/% $(BUILD)/san/obj/core/% $(BUILD)/mcu/core/%: LAYER_INCLUDES = $(CORE_INCLUDES)
$(BUILD)/obj/app/% $(BUILD)/san/obj/app/% $(BUILD)/mcu/app/%: LAYER_INCLUDES = $(APP_INCLUDES)
$(BUILD)/obj/platform/linux/% $(BUILD)/san/obj/platform/linux/%: LAYER_INCLUDES = $(PLATFORM_LINUX_INCLUDES)
$(BUILD)/san/obj/platform/mps2/%: LAYER_INCLUDES = $(APP_INCLUDES) -I$(MPS2_DIR)
# Position independent: the core objects also make the SIL shared library.
$(BUILD)/obj/core/%: PIC = -fPIC

.PHONY: all test run bench mcu clean distclean deps-build deps-test venv \
        test-c test-c-clang test-c-san test-py lib check-portable fuzz fuzz-build fuzz-smoke lint

all: lib $(BUILD)/rins-fw

lib: $(BUILD)/librins.so

# ------------------------------------------------------------------ set-up

deps-build:
	@tools/ensure-deps.sh build

deps-test:
	@tools/ensure-deps.sh build venv test

$(VENV)/.stamp: requirements.txt pyproject.toml
	@tools/ensure-deps.sh venv
	@echo "venv: creating $(VENV) from requirements.txt"
	@test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	@$(VPY) -m pip install -q pip==26.3
	@$(VPY) -m pip install -q -r requirements.txt
	@$(VPY) -m pip install -q --no-deps --no-build-isolation -e . > $(VENV)/install.log 2>&1 || { cat $(VENV)/install.log; exit 1; }
	@echo "venv: ready ($(VENV)); for rins on your PATH: source $(VENV)/bin/activate (or run $(VENV)/bin/rins)"
	@touch $@

venv: $(VENV)/.stamp

# ---------------------------------------------------------------- objects

HOST_CFLAGS = $(WARNINGS) $(OPT) $(PIC)
SAN_CFLAGS = $(WARNINGS) -O1 -g $(SAN)

$(CORE_OBJ) $(CORE_OBJ_SAN): $(CORE_HDR)
$(APP_OBJ) $(APP_OBJ_SAN): $(CORE_HDR) $(APP_HDR) $(CAN_GEN_H) $(MAVLINK_STAMP)
$(PLATFORM_LINUX_OBJ) $(PLATFORM_LINUX_OBJ_SAN): $(CORE_HDR) $(APP_HDR) $(PLATFORM_LINUX_HDR) $(CAN_GEN_H) $(MAVLINK_STAMP)

$(BUILD)/obj/%.o: firmware/src/%.c | deps-build
	@mkdir -p $(@D)
	$(CC) $(HOST_CFLAGS) $(LAYER_INCLUDES) -c $< -o $@

$(BUILD)/san/obj/%.o: firmware/src/%.c | deps-build
	@mkdir -p $(@D)
	$(CC) $(SAN_CFLAGS) $(LAYER_INCLUDES) -c $< -o $@

# The generated DBC code is part of the app (it packs and unpacks its frames).
$(BUILD)/obj/gen/%.o: $(GEN)/can/%.c $(CAN_GEN_H) | deps-build
	@mkdir -p $(@D)
	$(CC) $(HOST_CFLAGS) -I$(GEN)/can -c $< -o $@

$(BUILD)/san/obj/gen/%.o: $(GEN)/can/%.c $(CAN_GEN_H) | deps-build
	@mkdir -p $(@D)
	$(CC) $(SAN_CFLAGS) -I$(GEN)/can -c $< -o $@

$(BUILD)/lib%.a:
	@rm -f $@
	ar rcs $@ $^

$(BUILD)/librins_core.a: $(CORE_OBJ)
$(BUILD)/librins_app.a: $(APP_OBJ)
$(BUILD)/librins_linux.a: $(PLATFORM_LINUX_OBJ)
FIRMWARE_LIBS := $(BUILD)/librins_linux.a $(BUILD)/librins_app.a $(BUILD)/librins_core.a

# The SIL shared library: the same objects the firmware links.
$(BUILD)/librins.so: $(CORE_OBJ)
	$(CC) -shared -o $@ $^ -lm

# ------------------------------------------------------- generated sources

$(CAN_GEN_C) $(CAN_GEN_H) &: $(DBC) $(VENV)/.stamp
	@mkdir -p $(GEN)/can
	$(VENV)/bin/cantools generate_c_source --database-name rins_can_db -o $(GEN)/can $(DBC) >/dev/null

$(MAVLINK_STAMP): $(VENV)/.stamp
	@rm -rf $(GEN)/mavlink && mkdir -p $(GEN)/mavlink
	$(VPY) -m pymavlink.tools.mavgen --lang=C --wire-protocol=2.0 --output=$(GEN)/mavlink \
	  "$$($(VPY) -c 'import pymavlink, os; print(os.path.join(os.path.dirname(pymavlink.__file__), "dialects", "v20", "common.xml"))')" >/dev/null
	@touch $@

# ------------------------------------------------------ the Linux firmware

# The virtual target: the Linux main loop around the app and the same core
# objects the SIL library is made of (so HIL and SIL compute the same bits).
$(BUILD)/rins-fw: $(LINUX_DIR)/main.c $(FIRMWARE_LIBS)
	$(CC) $(WARNINGS) $(OPT) $(PLATFORM_LINUX_INCLUDES) $< $(FIRMWARE_LIBS) -lm -o $@

# A bench tool: steps build/librins.so over a sample file, for counting the
# core's instructions per step with callgrind (host/bench.py).
$(BUILD)/core-instructions: tools/core_instructions.c $(BUILD)/librins.so $(CORE_HDR)
	$(CC) $(WARNINGS) $(OPT) $(INCLUDES) $< -L$(BUILD) -lrins -Wl,-rpath,'$$ORIGIN' -o $@

# A host tool for tests: packs and unpacks DBC messages with the generated code.
$(BUILD)/dbc-roundtrip: tools/dbc_roundtrip.c $(BUILD)/obj/gen/rins_can_db.o $(CAN_GEN_H)
	$(CC) $(WARNINGS) $(OPT) -I$(GEN)/can $< $(BUILD)/obj/gen/rins_can_db.o -o $@

# ----------------------------------------------------------------- C tests

TEST_HDR := $(wildcard tests/c/*.h)

# The printf-free formatter of the board is checked against glibc's snprintf
# on the host (its source is plain C99).
$(BUILD)/tests/test_board_format: TEST_OBJ = $(BUILD)/obj/platform/mps2/board_format.o
$(BUILD)/tests/test_board_format: $(BUILD)/obj/platform/mps2/board_format.o
$(BUILD)/san/tests/test_board_format: TEST_OBJ = $(BUILD)/san/obj/platform/mps2/board_format.o
$(BUILD)/san/tests/test_board_format: $(BUILD)/san/obj/platform/mps2/board_format.o

$(BUILD)/tests/%: tests/c/%.c $(TEST_HDR) $(FIRMWARE_LIBS) | deps-test
	@mkdir -p $(@D)
	$(CC) $(WARNINGS) -Wno-missing-prototypes $(OPT) $(PLATFORM_LINUX_INCLUDES) -I$(MPS2_DIR) $< $(TEST_OBJ) $(FIRMWARE_LIBS) -lcmocka -lm -o $@

$(BUILD)/san/tests/%: tests/c/%.c $(TEST_HDR) $(PLATFORM_LINUX_OBJ_SAN) $(APP_OBJ_SAN) $(CORE_OBJ_SAN) | deps-test
	@mkdir -p $(@D)
	$(CC) $(SAN_CFLAGS) -Wno-missing-prototypes $(PLATFORM_LINUX_INCLUDES) -I$(MPS2_DIR) $< $(TEST_OBJ) $(PLATFORM_LINUX_OBJ_SAN) $(APP_OBJ_SAN) $(CORE_OBJ_SAN) -lcmocka -lm -o $@

# Golden SLCAN lines made by python-can's own encoder and decoder (the second
# implementation test_slcan.c checks the firmware's codec against).
SLCAN_VECTORS := $(GEN)/vectors/slcan_vectors.txt
$(SLCAN_VECTORS): tools/slcan_vectors.py $(VENV)/.stamp
	@mkdir -p $(@D)
	$(VPY) tools/slcan_vectors.py $@

test-c: $(addprefix $(BUILD)/tests/,$(C_TESTS)) $(SLCAN_VECTORS)
	@set -e; for t in $(filter $(BUILD)/tests/%,$^); do echo "== $$t"; $$t; done

# The same tests built with clang (objects in $(BUILD)/clang; the generated
# sources and the SLCAN vectors are shared, so made by this make before the
# sub-make starts: in make -j2 test a job beside it would make them too).
test-c-clang: $(CAN_GEN_H) $(MAVLINK_STAMP) $(SLCAN_VECTORS) | deps-test
	@$(MAKE) --no-print-directory CC=$(CLANG) BUILD=$(BUILD)/clang GEN=$(GEN) test-c

test-c-san: $(addprefix $(BUILD)/san/tests/,$(C_TESTS)) $(SLCAN_VECTORS)
	@set -e; for t in $(filter $(BUILD)/san/tests/%,$^); do echo "== $$t (ASan+UBSan)"; \
	  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 $$t; done

# The portability check: the objects of the core and the app (with the
# generated DBC code) take nothing from outside but pure C library functions
# and libm; no socket, file or clock (tools/check-portable.sh).
check-portable: $(CORE_OBJ) $(APP_OBJ)
	@tools/check-portable.sh $^

# -------------------------------------------------------------------- MCU

# The firmware on a Cortex-M7 board: QEMU's mps2-an500 (docs/mcu.md).  The
# image links the same core and app sources as the Linux target, compiled
# for the M7, with the board's startup, UART drivers, clock and printf-free
# snprintf (firmware/src/platform/mps2).  -fno-math-errno as on the host, so
# sqrt is the FPU's correctly rounded VSQRT on both (no errno wrapper).
MCU_FLAGS := -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb -Os -ffunction-sections -fdata-sections \
             -fno-math-errno
MCU_CORE_OBJ := $(call obj_of,$(BUILD)/mcu,$(CORE_SRC))
MCU_APP_OBJ := $(call obj_of,$(BUILD)/mcu,$(APP_SRC)) $(BUILD)/mcu/gen/rins_can_db.o
PLATFORM_MPS2_SRC := $(wildcard $(MPS2_DIR)/*.c)
PLATFORM_MPS2_HDR := $(wildcard $(MPS2_DIR)/*.h)
MCU_PLATFORM_OBJ := $(call obj_of,$(BUILD)/mcu,$(PLATFORM_MPS2_SRC))
PLATFORM_MPS2_INCLUDES := $(APP_INCLUDES) -I$(MPS2_DIR)
MCU_CFLAGS := $(WARNINGS) $(MCU_FLAGS) -ffp-contract=off -DFW_CONFIG_EXACT_NUMBERS
MCU_ELF := $(BUILD)/mcu/rins-fw-m7.elf

$(BUILD)/mcu/platform/mps2/% $(BUILD)/obj/platform/mps2/%: LAYER_INCLUDES = $(PLATFORM_MPS2_INCLUDES)
$(MCU_CORE_OBJ): $(CORE_HDR)
$(MCU_APP_OBJ): $(CORE_HDR) $(APP_HDR) $(CAN_GEN_H) $(MAVLINK_STAMP)
$(MCU_PLATFORM_OBJ): $(CORE_HDR) $(APP_HDR) $(PLATFORM_MPS2_HDR) $(CAN_GEN_H) $(MAVLINK_STAMP)

$(BUILD)/mcu/%.o: firmware/src/%.c | deps-test
	@mkdir -p $(@D)
	$(ARM_CC) $(MCU_CFLAGS) $(LAYER_INCLUDES) -c $< -o $@

$(BUILD)/mcu/gen/%.o: $(GEN)/can/%.c $(CAN_GEN_H) | deps-test
	@mkdir -p $(@D)
	$(ARM_CC) $(MCU_CFLAGS) -I$(GEN)/can -c $< -o $@

# newlib-nano for memcpy, strtod and friends; its stdio stays out (the
# image's own snprintf), and so do its start files (startup.c).
$(MCU_ELF): $(MPS2_DIR)/mps2_an500.ld $(MCU_PLATFORM_OBJ) $(MCU_APP_OBJ) $(MCU_CORE_OBJ)
	$(ARM_CC) $(MCU_FLAGS) -nostartfiles --specs=nano.specs -Wl,--gc-sections -Wl,-T,$(MPS2_DIR)/mps2_an500.ld \
	  -Wl,-Map,$(BUILD)/mcu/rins-fw-m7.map -Wl,--print-memory-usage $(MCU_PLATFORM_OBJ) $(MCU_APP_OBJ) $(MCU_CORE_OBJ) \
	  -lm -lc -lgcc -o $@ > $(BUILD)/mcu/link.log

# The size of the application's state (fw_app_t) as the target's ABI lays it
# out: one object whose only symbol is that large (read by mcu-report.sh).
$(BUILD)/mcu/probe/app_state.o: tools/mcu_app_state.c $(CORE_HDR) $(APP_HDR) $(CAN_GEN_H) $(MAVLINK_STAMP) | deps-test
	@mkdir -p $(@D)
	$(ARM_CC) $(MCU_CFLAGS) $(APP_INCLUDES) -c $< -o $@

mcu: $(MCU_ELF) $(BUILD)/mcu/probe/app_state.o
	@tools/mcu-report.sh $(BUILD)/mcu
	@NM=arm-none-eabi-nm tools/check-portable.sh $(MCU_CORE_OBJ) $(MCU_APP_OBJ)

# ------------------------------------------------------------ Python tests

# First, alone, the tests marked exclusive (they edit a core source, so the
# build changes under them); then the build is brought up to date again, and
# the rest run on PYTEST_WORKERS pytest-xdist workers, the tests of one
# xdist_group on one worker, in the order collected: the longest first
# (tests/python/conftest.py; no reordering of the groups by their size).
# The 25 slowest tests' times are printed at the end.
PYTEST_WORKERS ?= 2
TEST_PY_BUILT := $(BUILD)/librins.so $(BUILD)/rins-fw $(BUILD)/dbc-roundtrip $(MCU_ELF)
test-py: $(VENV)/.stamp $(TEST_PY_BUILT)
	$(VPY) -m pytest -q -m exclusive
	@$(MAKE) --no-print-directory -s $(TEST_PY_BUILT)
	$(VPY) -m pytest -q -m "not exclusive" -n $(PYTEST_WORKERS) --dist loadgroup --no-loadscope-reorder --durations=25

# ------------------------------------------------------------------- fuzz

# libFuzzer targets (tests/fuzz/fuzz_*.c), with ASan and UBSan, on objects
# of their own (coverage instrumentation): $(BUILD)/fuzz/fuzz_<target>.
# make fuzz runs each for FUZZ_SECONDS, make test for FUZZ_SMOKE_SECONDS,
# from the seeds in tests/fuzz/corpus/<target> (new inputs go to
# $(BUILD)/fuzz/corpus/<target>, never into git); tests/fuzz/run.sh says how.
FUZZ_SECONDS ?= 60
FUZZ_SMOKE_SECONDS ?= 10
FUZZ_TARGETS := $(patsubst tests/fuzz/fuzz_%.c,%,$(wildcard tests/fuzz/fuzz_*.c))
FUZZ_SAN := -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all -fno-omit-frame-pointer
FUZZ_CFLAGS := $(WARNINGS) -g -O1 $(FUZZ_SAN)
FUZZ_OBJ := $(call obj_of,$(BUILD)/fuzz/obj,$(CORE_SRC) $(APP_SRC) $(PLATFORM_LINUX_SRC)) $(BUILD)/fuzz/obj/gen/rins_can_db.o

$(BUILD)/fuzz/obj/core/%: LAYER_INCLUDES = $(CORE_INCLUDES)
$(BUILD)/fuzz/obj/app/%: LAYER_INCLUDES = $(APP_INCLUDES)
$(BUILD)/fuzz/obj/platform/linux/%: LAYER_INCLUDES = $(PLATFORM_LINUX_INCLUDES)
$(FUZZ_OBJ): $(CORE_HDR) $(APP_HDR) $(PLATFORM_LINUX_HDR) $(CAN_GEN_H) $(MAVLINK_STAMP)

$(BUILD)/fuzz/obj/%.o: firmware/src/%.c | deps-test
	@mkdir -p $(@D)
	$(CLANG) $(FUZZ_CFLAGS) -fsanitize=fuzzer-no-link $(LAYER_INCLUDES) -c $< -o $@

$(BUILD)/fuzz/obj/gen/%.o: $(GEN)/can/%.c $(CAN_GEN_H) | deps-test
	@mkdir -p $(@D)
	$(CLANG) $(FUZZ_CFLAGS) -fsanitize=fuzzer-no-link -I$(GEN)/can -c $< -o $@

$(BUILD)/fuzz/fuzz_%: tests/fuzz/fuzz_%.c tests/fuzz/fuzz_support.h tests/c/solution_check.h tests/c/fd_frame.h $(FUZZ_OBJ) | deps-test
	$(CLANG) $(FUZZ_CFLAGS) -Wno-missing-prototypes -fsanitize=fuzzer $(PLATFORM_LINUX_INCLUDES) -Itests/fuzz -Itests/c \
	  $< $(FUZZ_OBJ) -lm -o $@

fuzz-build: $(addprefix $(BUILD)/fuzz/fuzz_,$(FUZZ_TARGETS))

fuzz: fuzz-build
	@tests/fuzz/run.sh $(BUILD)/fuzz $(FUZZ_SECONDS) $(FUZZ_TARGETS)

fuzz-smoke: fuzz-build
	@tests/fuzz/run.sh $(BUILD)/fuzz $(FUZZ_SMOKE_SECONDS) $(FUZZ_TARGETS)

# ------------------------------------------------------------------ lint

# ruff and mypy read their settings from pyproject.toml, clang-format from
# .clang-format; all three are pinned in requirements.txt.  Every C file, a
# new one too, must follow .clang-format.
C_SOURCES := $(sort $(wildcard firmware/include/*/*.h firmware/src/*/*.[ch] firmware/src/platform/*/*.[ch] \
                     tests/c/*.[ch] tests/fuzz/*.[ch] tools/*.[ch]))

lint: $(VENV)/.stamp
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy
	$(VENV)/bin/clang-format --dry-run --Werror $(C_SOURCES)
	@echo "lint: ok (clang-format: $(words $(C_SOURCES)) files checked)"

# ---------------------------------------------------------------- targets

# Lint and the C phases (gcc, clang, portability, sanitizers, fuzz smoke,
# MCU build) depend on none of each other's results: two at a time, each
# one's output printed in one piece when it is done; then the Python tests.
test: deps-test $(VENV)/.stamp
	@$(MAKE) --no-print-directory -j2 --output-sync=target lint test-c test-c-clang check-portable test-c-san fuzz-smoke mcu
	@$(MAKE) --no-print-directory test-py

run: $(VENV)/.stamp all
	$(VPY) -m rins experiment --out $(OUT)

bench: $(VENV)/.stamp all $(BUILD)/core-instructions fuzz-build $(MCU_ELF)
	$(VPY) -m rins.bench

clean:
	rm -rf $(BUILD) $(OUT)

distclean: clean
	rm -rf $(VENV)
