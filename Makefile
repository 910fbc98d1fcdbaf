# aerialmanip-cg: derivation -> generated C -> compiled core -> applications.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# Two stamps: running needs the package alone (the lean core); the tests and code generation also
# need the `campaign`, `test`, `codegen`, `risk` and `pil` extras (pandas, pyarrow, dask, tqdm;
# pytest, ruff; CasADi and SymPy, pinned; OpenTURNS; Unicorn, ziglang, pyelftools, capstone).
STAMP := $(VENV)/.installed
DEV_STAMP := $(VENV)/.installed-dev
SOURCES := pyproject.toml setup.py $(wildcard generated/*) $(wildcard aerialmanip_cg/_native/*)

.PHONY: setup setup-dev codegen build run test bench lint clean firmware-deps firmware-example firmware-qemu readme-images

$(STAMP): $(SOURCES)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e .
	touch $(STAMP)

# The extras' packages alone: installing the package again with its extras would compile the core
# a second time.
$(DEV_STAMP): $(STAMP) pyproject.toml
	$(BIN)/python -c 'import tomllib; x = tomllib.load(open("pyproject.toml", "rb"))["project"]["optional-dependencies"]; print("\n".join(x["campaign"] + x["test"] + x["codegen"] + x["risk"] + x["pil"]))' > $(VENV)/extras.txt
	$(BIN)/python -m pip install --quiet -r $(VENV)/extras.txt
	touch $(DEV_STAMP)

setup: $(STAMP)

setup-dev: $(DEV_STAMP)

## Regenerate generated/ from derive/ (deterministic; commit the result).
codegen: $(DEV_STAMP)
	$(BIN)/python -m derive.codegen

## Recompile the core after a change to generated/ or aerialmanip_cg/_native/ (the setup stamp
## depends on both, so the core is compiled once, by the rule that installs the package).
build: setup

## The main job: the default scenario, figures and summary in out/default.
run: setup
	$(BIN)/aerialmanip-cg simulate default --out out/default

## The test suite (installs the cross compiler and QEMU first, for the firmware tests).
test: setup-dev firmware-deps
	$(BIN)/python -m pytest -q

bench: setup-dev firmware-deps
	$(BIN)/python benchmarks/bench_core.py
	$(BIN)/python benchmarks/bench_simulate.py
	$(BIN)/python benchmarks/bench_pairs.py $(if $(BASELINE),--baseline $(BASELINE))
	$(BIN)/python benchmarks/bench_campaign.py
	$(BIN)/python benchmarks/bench_firmware.py
	$(BIN)/python benchmarks/bench_pil.py
	$(BIN)/python benchmarks/bench_certificate.py
	$(BIN)/python benchmarks/bench_risk.py
	$(BIN)/python benchmarks/bench_tune.py
	$(BIN)/python benchmarks/bench_build.py
	$(BIN)/python benchmarks/bench_cache.py
	$(BIN)/python benchmarks/bench_urdf.py
	$(BIN)/python benchmarks/bench_air.py

## The README's images, from the code (docs/readme_images.py).
readme-images: setup-dev
	$(BIN)/python docs/readme_images.py

lint: setup-dev
	$(BIN)/ruff check .

clean:
	rm -rf build out *.egg-info aerialmanip_cg/*.so

## Debian packages of the firmware checks: the Cortex-M cross compiler, newlib, QEMU, valgrind.
FIRMWARE_PACKAGES := gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm valgrind
firmware-deps:
	@if ! command -v arm-none-eabi-gcc >/dev/null || ! command -v qemu-system-arm >/dev/null \
	    || ! command -v valgrind >/dev/null; then \
	  if [ "$$(id -u)" = 0 ]; then SUDO=; elif command -v sudo >/dev/null && sudo -n true 2>/dev/null; then SUDO=sudo; \
	  else echo "firmware tests need: sudo apt-get install $(FIRMWARE_PACKAGES)"; exit 1; fi; \
	  $$SUDO apt-get update -qq && $$SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(FIRMWARE_PACKAGES) >/dev/null; \
	fi

## The firmware example: a fixed-rate loop with the controller unit against the compiled plant.
PY ?= $(if $(wildcard $(BIN)/python),$(BIN)/python,$(PYTHON))
# -O1, as setup.py builds the core: the model compiles a third faster and runs as fast.
HOST_CFLAGS := -O1 -std=c99 -Wall -Wextra -Wpedantic -Wshadow -Werror -Igenerated
ARM_FLAGS := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -O2 -std=c99

# The data files come from the package: a fresh clone sets it up first.
build/firmware_scenario.txt build/qemu_states.h: examples/firmware/write_scenario.py scenarios/default.toml generated/amcg_model.h | $(STAMP)
	$(PY) examples/firmware/write_scenario.py scenarios/default.toml build

# The plant the example flies (1.7 MB of C), compiled once for both examples.
build/amcg_model.o: generated/amcg_model.c generated/amcg_model.h
	mkdir -p build
	$(CC) $(HOST_CFLAGS) -c generated/amcg_model.c -o $@

build/firmware-example: examples/firmware/main.c build/amcg_model.o generated/amcg_controller.c build/firmware_scenario.txt
	$(CC) $(HOST_CFLAGS) examples/firmware/main.c build/amcg_model.o generated/amcg_controller.c -lm -o $@

build/firmware-example-f32: examples/firmware/main.c build/amcg_model.o generated/amcg32_controller.c build/firmware_scenario.txt
	$(CC) $(HOST_CFLAGS) -DAMCG_F32 examples/firmware/main.c build/amcg_model.o generated/amcg32_controller.c -lm -o $@

firmware-example: build/firmware-example build/firmware-example-f32

## The single-precision controller on an emulated Cortex-M4F (QEMU mps2-an386, semihosting).
build/firmware-qemu.elf: examples/firmware/qemu/startup.c examples/firmware/qemu/main.c examples/firmware/qemu/link.ld generated/amcg32_controller.c build/qemu_states.h | firmware-deps
	arm-none-eabi-gcc $(ARM_FLAGS) -Wall -Wextra -Werror -Igenerated -Ibuild --specs=rdimon.specs -nostartfiles \
	  -T examples/firmware/qemu/link.ld examples/firmware/qemu/startup.c examples/firmware/qemu/main.c \
	  generated/amcg32_controller.c -lm -o $@

## Prints PASS or FAIL (and exits 0 or 1) after comparing the emulated outputs with the host's.
firmware-qemu: firmware-deps build/firmware-qemu.elf
	$(PY) examples/firmware/qemu/compare.py build/firmware-qemu.elf build/qemu_states.h
