# ParaView time series and off-screen pictures (vtk, render): postproc with its VTK stack,
# pinned as in requirements.lock.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - numpy=2.4.6
  - pandas=3.1.2
  - pyarrow=26.0.1
  - matplotlib=3.11.2
  - meshio=5.3.5
  - pyvista=0.49.3
  - vtk=9.7.2
  - jsonschema=4.26.0
  - pyyaml=6.0.4
  - tqdm=4.70.1
  - pip
  - pip:
      - -e ../..  # postproc (this repository)
