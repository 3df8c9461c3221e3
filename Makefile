# Targets: make demo | make test | make bench | make corpus | make extension (and demo-core, test-50, test-52, test-42, test-core)
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

VENV42 := .venv42
STAMP42 := $(VENV42)/.installed
# Blender 4.2 LTS smoke suite: register, bake small scenes against closed forms, operator behaviour,
# the previews and their undo, lightmaps, the extension zip installed in 4.2, textures and light-only
# bakes against Cycles, the baked light in materials and glTF
SMOKE42 := tests/blender/test_register.py tests/blender/test_truth.py tests/blender/test_operator.py \
           tests/blender/test_preview.py tests/blender/test_lightmap.py tests/blender/test_atlas.py \
           tests/blender/test_extension.py tests/blender/test_textures.py tests/blender/test_apply_materials.py

# Blender 5.2 LTS (bpy 5.2.3) needs Python 3.13: PYTHON313=/path/to/python3.13, or else the first of
# these that runs and has venv: python3.13 on PATH, `pyenv which python3.13`, the newest
# $(pyenv root)/versions/3.13*/bin/python3.13. Empty when there is none (test-52 then says so).
VENV52 := .venv52
STAMP52 := $(VENV52)/.installed
FIND_PYTHON313 := for p in python3.13 "$$(pyenv which python3.13 2>/dev/null)" \
  $$(ls -d "$$(pyenv root 2>/dev/null)"/versions/3.13*/bin/python3.13 2>/dev/null | sort -rV); do \
  [ -n "$$p" ] && "$$p" -c "import sys, venv, ensurepip; sys.exit(sys.version_info[:2] != (3, 13))" \
  >/dev/null 2>&1 && { command -v "$$p"; break; }; done
PYTHON313 ?= $(shell $(FIND_PYTHON313))

.PHONY: venv demo demo-core test test-50 test-52 run-52 test-42 test-core bench corpus extension clean

venv: $(STAMP)

$(STAMP): requirements.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	touch $(STAMP)

demo: $(STAMP)
	$(PY) scripts/demo_blender.py --out out

demo-core: $(STAMP)
	$(PY) scripts/demo.py --out out

# Everything on Blender 5.0 (bpy 5.0.1), the smoke suite on Blender 4.2 LTS, everything on Blender 5.2 LTS
# (bpy 5.2.3; skipped with a notice where no Python 3.13 is found).
test: test-50 test-42 test-52

test-50: $(STAMP)
	$(PY) -m pytest -q tests

$(STAMP42): requirements-42.txt
	$(PYTHON) -m venv $(VENV42)
	$(VENV42)/bin/python -m pip install --quiet --disable-pip-version-check -r requirements-42.txt
	touch $(STAMP42)

test-42: $(STAMP42)
	$(VENV42)/bin/python tests/run_pytest.py -q -p no:cacheprovider $(SMOKE42)

test-52:
	@py="$(PYTHON313)"; if [ -z "$$py" ]; then \
	  echo "make test-52: SKIPPED the Blender 5.2 LTS suite (bpy 5.2.3): no Python 3.13 found (looked for"; \
	  echo "  python3.13 on PATH, 'pyenv which python3.13', \$$(pyenv root)/versions/3.13*). Install Python 3.13"; \
	  echo "  or run: make test-52 PYTHON313=/path/to/python3.13"; \
	else $(MAKE) --no-print-directory run-52 PYTHON313="$$py"; fi

run-52: $(STAMP52)
	$(VENV52)/bin/python -m pytest -q -p no:cacheprovider tests

$(STAMP52): requirements-52.txt
	@$(PYTHON313) -c "import sys; sys.exit(sys.version_info[:2] != (3, 13))" || \
	  { echo "PYTHON313=$(PYTHON313) is not Python 3.13 (bpy 5.2.3 needs 3.13)"; exit 1; }
	$(PYTHON313) -m venv $(VENV52)
	$(VENV52)/bin/python -m pip install --quiet --disable-pip-version-check -r requirements-52.txt
	touch $(STAMP52)

test-core: $(STAMP)
	$(PY) -m pytest -q tests/core tests/support tests/test_architecture.py

$(VENV)/.bench-installed: $(STAMP) requirements-bench.txt
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements-bench.txt
	touch $@

bench: $(VENV)/.bench-installed
	$(PY) bench/bench_cornell.py

# The corpus (bench/corpus/, docs/bench/corpus.md): every user-style scene baked with the add-on's defaults
# and compared per corner with its cached Cycles reference (bench/corpus/refs/); writes
# bench/results/corpus.md and corpus.json. Scenes without a fresh reference are listed, not failed; bake
# them with: $(PY) bench/corpus/refs.py [--scenes ...]
corpus: $(STAMP)
	$(PY) bench/corpus/run.py

# Blender extension zips (one per platform) built with Blender's own builder shipped inside bpy: that of
# EXT_PY (default .venv's Blender 5.0; the tests pass their own Python). They carry embreex wheels for
# Python 3.11 (Blender 4.2 to 5.0) and 3.13 (5.1 and later), listed in blender_manifest.toml.
EXT_PY      ?= $(PY)
EXT_STAMP   := $(if $(filter $(PY),$(EXT_PY)),$(STAMP))
BLENDER_EXT  = $(shell $(EXT_PY) -c "import glob, importlib.util as u; \
  print(*glob.glob(u.find_spec('bpy').submodule_search_locations[0] + '/*/scripts/addons_core/bl_pkg/cli/blender_ext.py'))")
EMBREEX     := embreex==4.4.0.post1
WHEELS      := wheels/embreex-4.4.0.post1-cp311-cp311-manylinux_2_27_x86_64.manylinux_2_28_x86_64.whl \
               wheels/embreex-4.4.0.post1-cp311-cp311-win_amd64.whl \
               wheels/embreex-4.4.0.post1-cp313-cp313-manylinux_2_27_x86_64.manylinux_2_28_x86_64.whl \
               wheels/embreex-4.4.0.post1-cp313-cp313-win_amd64.whl

$(WHEELS): | $(EXT_STAMP)
	for py in 3.11 3.13; do for platform in manylinux_2_28_x86_64 win_amd64; do \
	  $(EXT_PY) -m pip download --quiet --disable-pip-version-check --no-deps --only-binary :all: \
	    --python-version $$py --platform $$platform -d wheels $(EMBREEX) || exit 1; done; done

extension: $(EXT_STAMP) $(WHEELS)
	rm -rf build/extension && mkdir -p build/extension dist
	cp -r radiosity_addon/. blender_manifest.toml build/extension/
	mkdir build/extension/wheels && cp $(WHEELS) build/extension/wheels/
	find build/extension -name __pycache__ -prune -exec rm -rf {} +
	@ext="$(BLENDER_EXT)"; [ -n "$$ext" ] || { echo "make extension: no blender_ext.py in the bpy of $(EXT_PY)"; exit 1; }; \
	  set -x; $(EXT_PY) "$$ext" validate build/extension && \
	  $(EXT_PY) "$$ext" build --source-dir build/extension --output-dir dist --split-platforms

clean:
	rm -rf out dist build .pytest_cache
