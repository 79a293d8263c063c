# rmsprl — every entry point a researcher needs. `make help` lists them.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
ARGS ?=
PYTEST_ARGS ?=
# The extras of pyproject.toml to install: dev (tests, lint); dev,sbx adds the JAX learner
# (learner=sbx_sac) and its tests, as CI does. One sentinel per set, so a new set installs.
EXTRAS ?= dev
comma := ,
INSTALLED := $(VENV)/.installed-$(subst $(comma),-,$(EXTRAS))
# bench: --quick runs every script on tiny budgets (a smoke run, not a measurement).
BENCH_ARGS ?=

# Grid searches (sweeps/, supplement B.1): one target per sweep file, for example
#   make sweep-two_door_rm_sprl BUDGET=paper LAUNCHER=joblib SEEDS=3
#   make sweep-report SWEEP=two_door_rm_sprl BUDGET=paper
SWEEPS := $(sort $(basename $(notdir $(wildcard sweeps/*.yaml))))
SWEEP_TARGETS := $(addprefix sweep-,$(SWEEPS))
# The budget of every run of the sweep: paper or quick (the grid's values win over both).
# Paper-budget targets print their number of runs and an estimate of their cost and start
# nothing until confirmed: CONFIRM=1.
BUDGET ?= paper
CONFIRM ?=
# After a command that stops unconfirmed (rmsprl.analysis.cost.NOT_CONFIRMED, exit code 3): the
# target ends there, quietly (exit 0, no make error), having printed the cost; other failures
# stay failures.
UNLESS_CONFIRMED = ; rc=$$?; if [ $$rc -eq 3 ]; then exit 0; elif [ $$rc -ne 0 ]; then exit $$rc; fi;
# local (one run after another: Hydra's basic launcher), joblib (parallel on this machine),
# submitit_local, slurm (conf/hydra/launcher/slurm.yaml), or seed_groups: the seeds of each
# setting trained in one process, in lockstep (learner=batched_sac, JAX: the sbx extra;
# GROUP_JOBS groups at once). Its runs are learner=batched_sac runs, kept apart from SB3's.
# seed_groups_slurm: each seed group as one Slurm job (docs/cluster.md; PARTITION etc. below).
LAUNCHER ?= local
HYDRA_LAUNCHER = $(if $(filter local,$(LAUNCHER)),basic,$(LAUNCHER))
# basic (Hydra's), optuna_grid (Optuna's grid sampler, conf/hydra/sweeper/optuna_grid.yaml), or
# tpe: an Optuna study of the grid's values with pruning, TRIALS trials (rmsprl/tuning/tuner.py;
# at BUDGET=paper the cost printed is the full grid's, a bound).
SWEEPER ?= basic
TRIALS ?= 20
# Seeds 1..SEEDS for every setting.
SEEDS ?= 3
# joblib: runs at once (-1: one per core).
JOBS ?= -1
# seed_groups: seed groups at once, each in its own process pinned to a core (one per core;
# what the paper-budget targets' wall-time estimates assume).
GROUP_JOBS ?= $(shell nproc 2>/dev/null || echo 1)
# slurm: sbatch's partition (null: the cluster's default), time limit in minutes, CPUs per run
# and memory per run in GB.
PARTITION ?= null
TIME_MIN ?= 720
CPUS ?= 1
MEM_GB ?= 4
# sweep-report: the sweep's directory (or SWEEP= and BUDGET=), and extra options
# (REPORT_ARGS="--metric eval_success --tolerance 0.02").
SWEEP ?= two_door_rm_sprl
SWEEP_DIR ?= multirun/$(SWEEP)/$(BUDGET)
REPORT_ARGS ?=

LAUNCHER_ARGS_joblib = hydra.launcher.n_jobs=$(JOBS)
LAUNCHER_ARGS_seed_groups = learner=batched_sac hydra.launcher.n_jobs=$(GROUP_JOBS)
LAUNCHER_ARGS_slurm = hydra.launcher.partition=$(PARTITION) hydra.launcher.timeout_min=$(TIME_MIN) \
	hydra.launcher.cpus_per_task=$(CPUS) hydra.launcher.mem_gb=$(MEM_GB)
LAUNCHER_ARGS_submitit_slurm = $(LAUNCHER_ARGS_slurm)
LAUNCHER_ARGS_seed_groups_slurm = learner=batched_sac $(LAUNCHER_ARGS_slurm)
SWEEPER_ARGS_tpe = hydra.sweeper.n_trials=$(TRIALS)

# Figures 2-5, Tables 4-5 and the published-variant comparison, from runs (methods x seeds 1..SEEDS
# at BUDGET, launched with LAUNCHER; finished runs are reused), written to results/<BUDGET>/
# with the report page results/<BUDGET>/README.md:
#   make fig2 BUDGET=quick LAUNCHER=joblib      make compare_published BUDGET=long
# RUN_ROOT and REPORT_DIR move the run root and the output folder: from a root of kept runs
# (python -m rmsprl.rundir.keep), make report RUN_ROOT=docs/results/<x>/runs REPORT_DIR=docs/results/<x>
# rebuilds a committed report without running anything.
EXPERIMENTS := fig2 fig3 fig4 fig5 table4 table5 compare_published
RUN_ROOT ?= outputs
REPORT_DIR ?= results/$(BUDGET)

# check-mapping: the case whose map F is checked (and derived).
CASE ?= two_door
# tables: where Tables 1–3 (rendered from conf/) are written.
RESULTS ?= results

.PHONY: help install run test test-slow slurm-up slurm-down slurm-test lint format clean sweeps sweep-report $(SWEEP_TARGETS) \
	check-mapping tables table1 table2 table3 bench $(EXPERIMENTS) figures report \
	learner-equivalence

help:
	@echo "make run ARGS='case=two_door teacher=rm_sprl budget=quick'   one curriculum run"
	@echo "make test        the test suite (CI; slow tests excluded)"
	@echo "make test-slow   only the slow tests"
	@echo "make slurm-test  a one-node Slurm on this machine, the tests marked slurm against it"
	@echo "make slurm-up / make slurm-down   start / stop that cluster (SLURM_CONF=.slurm/slurm.conf)"
	@echo "make lint        ruff lint and format check"
	@echo "make format      ruff format and autofix"
	@echo "make sweeps      list the grid searches (make sweep-<name> BUDGET= LAUNCHER= SEEDS=)"
	@echo "make sweep-report SWEEP=<name> BUDGET=paper   rank a sweep's settings"
	@echo "make check-mapping CASE=two_door   check the case's F and derive the smallest one"
	@echo "make tables      Tables 1-3 of the supplement, rendered from conf/ (RESULTS=results)"
	@echo "make fig2 BUDGET=quick LAUNCHER=joblib   a figure/table from its runs: $(EXPERIMENTS)"
	@echo "                 (BUDGET=paper, the default, prints the runs' cost; CONFIRM=1 starts them)"
	@echo "make figures     all of them;  make report   only re-aggregate what has finished"
	@echo "make bench       every benchmark of bench/, all figures as name: value lines at the end"
	@echo "make learner-equivalence   SB3 SAC vs the seed-batched SAC on Pendulum-v1, 5 seeds each"
	@echo "                 (BENCH_ARGS=--quick: a smoke run of the scripts in under a minute)"

install: $(INSTALLED)

# torch first and pinned: 2.13.0 is the CPU build on this kind of machine; an unpinned torch
# pulls a multi-GB CUDA build.
$(INSTALLED): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet torch==2.13.0
	$(BIN)/python -m pip install --quiet -e '.[$(EXTRAS)]'
	touch $@

run: install
	$(BIN)/python -m rmsprl $(ARGS)

# The tests cover learner=sbx_sac too, so they install the sbx extra.
TEST_EXTRAS := $(if $(findstring sbx,$(EXTRAS)),$(EXTRAS),$(EXTRAS),sbx)

test:
	@$(MAKE) --no-print-directory install EXTRAS=$(TEST_EXTRAS)
	$(BIN)/python -m pytest -m "not slow and not slurm" $(PYTEST_ARGS)

test-slow:
	@$(MAKE) --no-print-directory install EXTRAS=$(TEST_EXTRAS)
	$(BIN)/python -m pytest -m slow $(PYTEST_ARGS)

# A one-node Slurm on this machine (cluster/local_slurm.py, as root: Debian's slurm-wlm, munge,
# mariadb-server and slurmdbd installed where missing; config and logs in .slurm/). slurm-test
# brings it up, runs the tests marked slurm against it and brings it down, whatever they did.
SLURM_CONF_FILE := $(CURDIR)/.slurm/slurm.conf

slurm-up:
	$(PYTHON) cluster/local_slurm.py up

slurm-down:
	$(PYTHON) cluster/local_slurm.py down

slurm-test:
	@$(MAKE) --no-print-directory install EXTRAS=$(TEST_EXTRAS)
	@$(PYTHON) cluster/local_slurm.py up || { $(PYTHON) cluster/local_slurm.py down; exit 1; }; \
	SLURM_CONF=$(SLURM_CONF_FILE) $(BIN)/python -m pytest -m slurm tests/test_slurm.py $(PYTEST_ARGS); \
	rc=$$?; $(PYTHON) cluster/local_slurm.py down; exit $$rc

lint: install
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: install
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .

sweeps:
	@echo "grid searches of supplement B.1 (sweeps/README.md), run as make sweep-<name>:"
	@for s in $(SWEEPS); do echo "  sweep-$$s"; done

$(SWEEP_TARGETS): sweep-%: install
	$(if $(filter paper,$(BUDGET)),$(BIN)/python -m rmsprl.analysis.cost sweep $* --seeds $(SEEDS) \
		$(if $(CONFIRM),--confirm) $(filter learner=%,$(LAUNCHER_ARGS_$(LAUNCHER)) $(ARGS)) \
		$(UNLESS_CONFIRMED)) \
	$(BIN)/python -m rmsprl -m --config-name $* budget=$(BUDGET) \
		hydra/launcher=$(HYDRA_LAUNCHER) hydra/sweeper=$(SWEEPER) 'seed=range(1,$(shell expr $(SEEDS) + 1))' \
		$(LAUNCHER_ARGS_$(LAUNCHER)) $(SWEEPER_ARGS_$(SWEEPER)) $(ARGS)

sweep-report: install
	$(BIN)/python -m rmsprl.analysis.sweep_report $(SWEEP_DIR) $(REPORT_ARGS)

check-mapping: install
	$(BIN)/python -m rmsprl.app.check_mapping case=$(CASE) $(ARGS)

tables: install
	$(BIN)/python -m rmsprl.analysis.tables --out $(RESULTS)

table1 table2 table3: install
	$(BIN)/python -m rmsprl.analysis.tables $@ --out $(RESULTS)

$(EXPERIMENTS): install
	$(BIN)/python -m rmsprl.analysis.figures $@ --budget $(BUDGET) --seeds $(SEEDS) \
		--runs $(RUN_ROOT) --out $(REPORT_DIR) $(if $(CONFIRM),--confirm) -- \
		hydra/launcher=$(HYDRA_LAUNCHER) $(LAUNCHER_ARGS_$(LAUNCHER)) $(ARGS) \
		$(UNLESS_CONFIRMED)

figures: $(EXPERIMENTS)

report: install
	$(BIN)/python -m rmsprl.analysis.figures $(EXPERIMENTS) --no-launch --budget $(BUDGET) \
		--seeds $(SEEDS) --runs $(RUN_ROOT) --out $(REPORT_DIR) -- $(ARGS)

# Every script of bench/ (with the sbx extra, for learner_speedup_*); all figures at the end.
bench:
	@$(MAKE) --no-print-directory install EXTRAS=$(TEST_EXTRAS)
	cd bench && ../$(BIN)/python run_all.py $(BENCH_ARGS)

# SB3's SAC and the seed-batched SAC (learner=batched_sac) on Pendulum-v1, 5 seeds each (about
# 45 min on this 2-core machine), into docs/results/learner_equivalence/pendulum/.
learner-equivalence:
	@$(MAKE) --no-print-directory install EXTRAS=$(TEST_EXTRAS)
	$(BIN)/python bench/learner_equivalence.py pendulum \
		--out docs/results/learner_equivalence/pendulum $(ARGS)

clean:
	rm -rf outputs multirun .pytest_cache .ruff_cache
