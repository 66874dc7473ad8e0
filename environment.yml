# conda users: `conda env create -f environment.yml && conda activate mpcc`
# (the same dependencies as pyproject.toml; pip installs the package itself in editable mode)
name: mpcc
channels:
  - conda-forge
dependencies:
  - python>=3.10
  - casadi>=3.6.5
  - numpy>=1.24
  - scipy>=1.10
  - control>=0.10
  - cvxpy>=1.4
  - matplotlib>=3.7
  - ipywidgets>=8.0
  - jupyterlab>=4.0
  - tqdm>=4.60
  # test extra
  - pytest>=7
  - nbmake>=1.5
  - hypothesis>=6.80
  - pytest-xdist>=3.3
  - numpydoc>=1.6
  # dev extra
  - pyinstrument>=4.6
  - nbstripout>=0.6
  - ruff>=0.4
  - pip
  - pip:
      - -e .
