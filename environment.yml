# Conda environment for twolink-edu: the same dependencies as pyproject.toml
# (the project's dependencies plus every extra: torch, grading, ray, site, dev and bench (stable-baselines3, for
# benchmarks/vs_sb3.py and the test that it trains on the spatial arm); tests/test_project.py checks the two lists
# agree).
#   conda env create -f environment.yml && conda activate twolink-edu
name: twolink-edu
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - numpy>=1.26
  - matplotlib>=3.8
  - pymunk>=7.0
  - gymnasium>=1.1
  - ipywidgets>=8.0
  - jupyterlab>=4.0
  - tqdm>=4.66
  - threadpoolctl>=3.1
  - psutil>=5.9
  - mujoco>=3.2
  - imageio>=2.14
  - pytorch>=2.2
  - pytest>=8.0
  - pytest-timeout>=2.3
  - pytest-xdist>=3.5
  - nbval>=0.11
  - nbformat>=5.9
  - ruff>=0.6
  - ray-core>=2.9
  - stable-baselines3>=2.3
  - sphinx>=7.2
  - myst-nb>=1.1
  - sphinx-book-theme>=1.1
  - nbclient>=0.10
  - playwright>=1.45
  - pip:
      - otter-grader>=7.0,<8
      - django-static-mathjax>=3.2
      - axe-playwright-python>=0.1.8
      - pypdf>=4.0
      - --no-deps -e .
