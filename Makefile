# Two commands do everything on a fresh machine (both idempotent):
#   make demo   set up, then run the demo scene end to end (results/demo/)
#   make test   set up, then run the test suite
SNAKEMAKE := .venv/bin/snakemake
CORES ?= 2

.PHONY: setup demo paper test lint bench clean
setup:
	@bash scripts/setup.sh

demo: setup
	$(SNAKEMAKE) --cores $(CORES)

paper: setup
	$(SNAKEMAKE) --cores $(CORES) --config scenes=paper

test: setup
	.venv/bin/python -m pytest $(PYTEST_ARGS)

lint: setup
	$(SNAKEMAKE) --lint

clean:
	rm -rf results .snakemake
