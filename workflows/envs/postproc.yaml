# Post-processing rules (analyse, figures, sweep tables): postproc and the pinned packages of
# requirements.lock that it imports.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - numpy=2.4.6
  - pandas=3.1.2
  - pyarrow=26.0.1
  - matplotlib=3.11.2
  - jsonschema=4.26.0
  - pyyaml=6.0.4
  - tqdm=4.70.1
  - pip
  - pip:
      - -e ../..  # postproc (this repository)
