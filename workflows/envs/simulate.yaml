# LIGGGHTS phases (deposit, impact, and the accuracy study's): MPI and the `postproc provenance`
# / `postproc checkpoint` of this repository. LIGGGHTS 3.8.0 itself is not on conda-forge: it
# comes from Debian (`apt-get install liggghts`, scripts/setup.sh) and must be on PATH.
channels:
  - conda-forge
dependencies:
  - openmpi
  - coreutils  # stdbuf
  - python=3.11
  - numpy=2.4.6
  - pandas=3.1.2
  - pyarrow=26.0.1
  - jsonschema=4.26.0
  - pyyaml=6.0.4
  - tqdm=4.70.1
  - pip
  - pip:
      - -e ../..  # postproc (this repository)
