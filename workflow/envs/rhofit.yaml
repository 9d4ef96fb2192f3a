# Software of every rule: Python 3.11 and rhofit with its dependencies (pyproject.toml).
# Used with `snakemake --sdm conda`; the default run uses the active virtual environment.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -e ../..
