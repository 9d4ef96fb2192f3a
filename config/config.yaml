# rhofit pipeline configuration. Every key is validated against
# workflow/schemas/config.schema.yaml.

verification:
  # true: a coarse sweep of resolutions (seconds); false: the full sweep of the report (~1 min)
  quick: false
  # timing repeats per resolution; the report keeps the minimum (the machine is shared)
  repeats: 5

synthetic:
  # seed of the synthetic cohort (rule synthetic_cohort, `rhofit synth`); the shipped data
  # were made with this seed
  seed: 20170619
  # marked paths per kymograph and points per path (the seed marked 10 x 13)
  paths_per_kymograph: 10
  points_per_path: 13
