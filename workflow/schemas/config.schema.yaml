$schema: "https://json-schema.org/draft/2020-12/schema"
description: rhofit pipeline configuration (config/config.yaml)
type: object
properties:
  verification:
    type: object
    properties:
      quick:
        type: boolean
        description: coarse sweep instead of the full one
      repeats:
        type: integer
        minimum: 1
        description: timing repeats; the minimum is kept
    required: [quick, repeats]
    additionalProperties: false
  synthetic:
    type: object
    properties:
      seed: {type: integer, minimum: 0}
      paths_per_kymograph: {type: integer, minimum: 2}
      points_per_path: {type: integer, minimum: 3}
    required: [seed, paths_per_kymograph, points_per_path]
    additionalProperties: false
required: [verification, synthetic]
