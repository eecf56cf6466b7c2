# Two commands do everything on a fresh machine (both idempotent):
#   make demo   set up, then run the demo scene end to end (results/demo/)
#   make test   set up (with SLURM for its test, where root), then run the test suite (make test-fast: the fast tier only)
SNAKEMAKE := .venv/bin/snakemake
PYTHON := .venv/bin/python
CORES ?= 2

.PHONY: setup demo paper ensemble test test-fast lint bench bench-quick accuracy docs clean
setup:
	@bash scripts/setup.sh

demo: setup
	$(SNAKEMAKE) --cores $(CORES) --rerun-incomplete

paper: setup
	$(SNAKEMAKE) --cores $(CORES) --rerun-incomplete --config scenes=paper

# 20 realisations of the paper scene (seed and impact point), statistics in results/paper-ensemble/ensemble/
ensemble: setup
	$(SNAKEMAKE) --cores $(CORES) --rerun-incomplete --config scenes=paper-ensemble

# scripts/slurm_setup.sh installs SLURM for tests/integration/test_slurm.py where it can (root and
# apt-get); there the test must then run (REQUIRE_SLURM=1: a cluster that does not start fails it),
# elsewhere it is skipped with the reason
test: setup
	if bash scripts/slurm_setup.sh; then export REQUIRE_SLURM=1; fi; $(PYTHON) -m pytest $(PYTEST_ARGS)

# the fast tier: unit tests on hand-made data, no LIGGGHTS, no Snakemake (under 30 s)
test-fast: setup
	$(PYTHON) -m pytest -m "not slow" $(PYTEST_ARGS)

# ruff (pyproject.toml [tool.ruff]), snakefmt (line length 110) and Snakemake's own lint
lint: setup
	.venv/bin/ruff check postproc benchmarks workflows/scripts scripts tests
	.venv/bin/snakefmt --check Snakefile workflows/rules
	$(SNAKEMAKE) --lint

# performance figures -> docs/benchmarks.md (see benchmarks/__main__.py); BENCH_ARGS for more options
bench: setup
	$(PYTHON) benchmarks $(BENCH_ARGS)

bench-quick: setup
	$(PYTHON) benchmarks --quick $(BENCH_ARGS)

# accuracy against cost on 5 seeds -> results/accuracy/, docs/accuracy.md, docs/accuracy_summary.md
# (about 45 min on 2 quiet cores; then scripts/gen_readme.py for the README section)
accuracy: setup
	$(SNAKEMAKE) --cores $(CORES) --rerun-incomplete accuracy --configfile workflows/config/accuracy.yaml

# every generated document of docs/ and the README sections that quote them
docs: setup
	$(SNAKEMAKE) --cores $(CORES) --rerun-incomplete --config scenes=paper
	$(SNAKEMAKE) --cores $(CORES) --rerun-incomplete results/paper/sweep/mode=files/tables/summary.json \
		--configfile workflows/config/paper-files.yaml
	$(PYTHON) scripts/live_vs_files.py
	.venv/bin/postproc render results/paper/impact --out results/paper/render-docs \
		--tables results/paper/tables --width 1200 --height 700
	$(PYTHON) scripts/paper_docs.py
	$(PYTHON) scripts/reproduction.py results/paper/tables --out docs/reproduction.md
	$(PYTHON) scripts/scene_speedup.py
	HARD_CASES_JSON=results/hard_cases.json $(PYTHON) -m pytest -q tests/validation/test_hard_cases.py \
		&& $(PYTHON) scripts/gen_hard_cases_table.py results/hard_cases.json
	$(SNAKEMAKE) --cores $(CORES) --rerun-incomplete --configfile workflows/config/restitution.yaml
	$(PYTHON) scripts/restitution_docs.py
	$(SNAKEMAKE) --cores $(CORES) --rerun-incomplete --config scenes=paper-ensemble
	$(PYTHON) scripts/ensemble_docs.py results/paper-ensemble/ensemble --docs docs \
		--restitution results/rebound-ensemble/sweep/restitution_quantiles.csv
	cp results/paper-ensemble/ensemble/reproduction.md docs/reproduction_ensemble.md
	$(PYTHON) scripts/gen_readme.py

clean:
	rm -rf results .snakemake
