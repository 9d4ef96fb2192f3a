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
required: [verification]
