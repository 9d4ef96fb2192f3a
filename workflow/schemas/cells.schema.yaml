$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  One row of the cell sheet (cells of config.yaml; shipped: data/synthetic/cells.tsv), as
  parsed by rhofit.io.sheet (numbers as numbers, empty optional cells as null). Documented
  in config/README.md.
type: object
properties:
  cell_id: {type: string, pattern: "^[A-Za-z0-9][A-Za-z0-9_.-]*$"}
  condition: {type: string}
  scene: {type: string, enum: [kymograph, strain_energy]}
  data: {type: string, minLength: 1}
  L_um: {type: number, exclusiveMinimum: 0}
  l0_um: {type: number, exclusiveMinimum: 0}
  pulses: {type: string, pattern: "^[0-9.eE+-]+:[0-9.eE+-]+(;[0-9.eE+-]+:[0-9.eE+-]+)*$"}
  width_um: {type: [number, "null"], exclusiveMinimum: 0}
  pixel_size_um: {type: [number, "null"], exclusiveMinimum: 0}
  frame_interval_s: {type: [number, "null"], exclusiveMinimum: 0}
  coord_units: {type: [string, "null"], enum: [pixel, calibrated, null]}
  center_x: {type: [number, "null"]}
  time_axis: {type: [string, "null"], enum: [x, y, null]}
  image: {type: [string, "null"]}
  history_s: {type: [number, "null"], minimum: 0}
  notes: {type: [string, "null"]}
required: [cell_id, condition, scene, data, L_um, l0_um, pulses]
additionalProperties: false
