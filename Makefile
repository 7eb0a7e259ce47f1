# HOME-lab: `make demo` and `make test` work on a fresh clone (Python >= 3.11 on PATH).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.setup-stamp
EXTRAS ?= dev,slurm

.PHONY: setup setup-av2 test test-fast lint format typecheck bench demo reproduce report clean

setup: $(STAMP)

# Reinstalls only when pyproject.toml or this file changes. torch is pinned in pyproject.toml
# (CPU build). The slurm extra (Hydra's submitit launcher) is installed so its tests run.
$(STAMP): pyproject.toml Makefile
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[$(EXTRAS)]'
	touch $(STAMP)

# Optional: the official av2 package (for cross-checks; HOME-lab reads Argoverse 2 without it).
# av2 depends on opencv-python (GUI build, needs libGL), which shares the cv2/ folder with the
# headless build: remove both, then put the headless one back without touching av2.
setup-av2: setup
	$(PY) -m pip install --quiet -e '.[$(EXTRAS),av2]'
	$(PY) -m pip uninstall --yes --quiet opencv-python opencv-python-headless
	$(PY) -m pip install --quiet --no-deps 'opencv-python-headless>=4.9'

test: setup
	$(PY) -m pytest -q tests

test-fast: setup
	$(PY) -m pytest -q -m "not slow" tests

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

format: setup
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

typecheck: setup
	$(VENV)/bin/mypy

bench: setup
	$(PY) -m bench

# make demo: the demo world (generated on first use) -> HOME and the constant-velocity baseline
# -> every sampler on val (fits the probability calibration, chooses KMeans' heatmap power) and
# on the test split (applies both),
# with the checkpoint chosen on val -> reports/demo/.
# Each line is a command a user can run alone.
DEMO       := runs/demo
AV2_SAMPLE := tests/fixtures/av2_sample/0a1e6f0a-1817-4a98-b02e-db8c9327d151
demo: setup
	$(PY) -m home_lab.train preset=demo hydra.run.dir=$(DEMO)/home
	$(PY) -m home_lab.train preset=demo model=constant_velocity hydra.run.dir=$(DEMO)/constant_velocity
	$(PY) -m home_lab.evaluate ckpt_path=$(DEMO)/home split=val sampler=all sampler.kmeans_power=fit hydra.run.dir=$(DEMO)/calibrate
	$(PY) -m home_lab.evaluate ckpt_path=$(DEMO)/home split=test sampler=all sampler.kmeans_power=fit calibration_from=$(DEMO)/calibrate hydra.run.dir=$(DEMO)/evaluate
	$(PY) -m home_lab.report runs=$(DEMO) out=reports/demo qualitative_scene=$(AV2_SAMPLE)

# Every table and figure of the paper and the Argoverse 2 table: sweeps -> evaluation ->
# reports/ (SCALE = the preset: demo, about 24 min on 2 CPU cores; medium, about 20 hours for
# the paper's tables, in pieces: sweeps/README.md). make reproduce SCALE=paper DATA=argoverse1
# ROOT=/data/av1. RESUME=true goes on where a stopped one stopped (finished runs and
# evaluations kept); LAUNCHER=joblib trains one job per core at once (1.3x the samples/s of
# one job on 2 cores).
SCALE    ?= demo
DATA     ?= synth
ROOT     ?=
RESUME   ?= false
LAUNCHER ?= basic
reproduce: setup
	$(PY) sweeps/reproduce.py scale=$(SCALE) dataset=$(DATA) resume=$(RESUME) launcher=$(LAUNCHER) $(if $(ROOT),root=$(ROOT))

report: setup
	$(PY) -m home_lab.report qualitative_scene=$(AV2_SAMPLE)

clean:
	rm -rf outputs multirun runs data_cache .pytest_cache
