# Set-up and entry points.  `make demo` and `make test` each do the whole set-up.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

DEMO_SCENE  := scenes/demo_street/demo_street.xml
DEMO_FRAMES := 4
DEMO_SPP    := 16

.PHONY: install test demo propeller bench bench-quick clean

install: $(STAMP)

$(STAMP): pyproject.toml constraints.txt tools/ensure_llvm.py
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[test,jcd,ray]'
	$(BIN)/python tools/ensure_llvm.py
	touch $(STAMP)

test: install
	$(BIN)/python -m pytest -q tests

demo: install
	$(BIN)/rssim check $(DEMO_SCENE) --diagram out/demo_timing.png
	$(BIN)/rssim render $(DEMO_SCENE) --out out/demo --frames $(DEMO_FRAMES) --spp $(DEMO_SPP) \
	  --streams rs_blur,gs_sharp

propeller: install
	$(BIN)/rssim render scenes/propeller/propeller.xml --out out/propeller --start-frame 1 --frames 4 \
	  --spp 16 --streams rs_sharp,rs_blur,gs_sharp

bench-quick: install
	$(BIN)/python benchmarks/render_overhead.py --quick
	$(BIN)/python benchmarks/jcd_speed.py --quick

bench: install
	$(BIN)/python benchmarks/render_overhead.py
	$(BIN)/python benchmarks/jcd_speed.py

clean:
	rm -rf out .pytest_cache
