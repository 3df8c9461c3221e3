# Targets: make demo | make test | make bench | make extension (and demo-core, test-50, test-42, test-core)
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

VENV42 := .venv42
STAMP42 := $(VENV42)/.installed
# Blender 4.2 LTS smoke suite: register, bake small scenes against closed forms, operator behaviour
SMOKE42 := tests/blender/test_register.py tests/blender/test_truth.py tests/blender/test_operator.py

.PHONY: venv demo demo-core test test-50 test-42 test-core bench extension clean

venv: $(STAMP)

$(STAMP): requirements.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	touch $(STAMP)

demo: $(STAMP)
	$(PY) scripts/demo_blender.py --out out

demo-core: $(STAMP)
	$(PY) scripts/demo.py --out out

# Everything on Blender 5.0 (bpy 5.0.1), then the smoke suite on Blender 4.2 LTS.
test: test-50 test-42

test-50: $(STAMP)
	$(PY) -m pytest -q tests

$(STAMP42): requirements-42.txt
	$(PYTHON) -m venv $(VENV42)
	$(VENV42)/bin/python -m pip install --quiet --disable-pip-version-check -r requirements-42.txt
	touch $(STAMP42)

test-42: $(STAMP42)
	$(VENV42)/bin/python tests/run_pytest.py -q -p no:cacheprovider $(SMOKE42)

test-core: $(STAMP)
	$(PY) -m pytest -q tests/core

$(VENV)/.bench-installed: $(STAMP) requirements-bench.txt
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements-bench.txt
	touch $@

bench: $(VENV)/.bench-installed
	$(PY) bench/bench_cornell.py

# Blender extension zips (one per platform) built with Blender's own builder shipped inside bpy.
BLENDER_EXT := $(VENV)/lib/python3.11/site-packages/bpy/5.0/scripts/addons_core/bl_pkg/cli/blender_ext.py
EMBREEX     := embreex==4.4.0.post1
WHEELS      := wheels/embreex-4.4.0.post1-cp311-cp311-manylinux_2_27_x86_64.manylinux_2_28_x86_64.whl \
               wheels/embreex-4.4.0.post1-cp311-cp311-win_amd64.whl
WHEEL_PIP   := $(PY) -m pip download --quiet --no-deps --only-binary :all: --python-version 3.11 -d wheels

$(WHEELS): | $(STAMP)
	$(WHEEL_PIP) --platform manylinux_2_28_x86_64 $(EMBREEX)
	$(WHEEL_PIP) --platform win_amd64 $(EMBREEX)

extension: $(STAMP) $(WHEELS)
	rm -rf build/extension && mkdir -p build/extension dist
	cp -r radiosity_addon/. blender_manifest.toml build/extension/
	cp -r wheels build/extension/wheels
	find build/extension -name __pycache__ -prune -exec rm -rf {} +
	$(PY) $(BLENDER_EXT) validate build/extension
	$(PY) $(BLENDER_EXT) build --source-dir build/extension --output-dir dist --split-platforms

clean:
	rm -rf out dist build .pytest_cache
