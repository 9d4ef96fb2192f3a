# rhofit pipeline configuration. Every key is validated against
# workflow/schemas/config.schema.yaml.

verification:
  # true: a coarse sweep of resolutions (seconds); false: the full sweep of the report (~1 min)
  quick: false
  # timing repeats per resolution; the report keeps the minimum (the machine is shared)
  repeats: 5
