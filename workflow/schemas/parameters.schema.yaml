$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  One row of the parameter table (config/parameters.tsv, PEtab-like): what is fitted, on
  which scale, within which bounds, in the scene of a kind of cell. Numbers as numbers, empty
  optional cells left out. The reader (rhofit.io.parameter_table.read_parameter_table) checks
  what a row schema cannot: the known ids of each scene, lower <= nominal <= upper, log10
  bounds positive, a fitted parameter on log10 (a nuisance term on lin).
type: object
properties:
  parameter_id:
    type: string
    pattern: "^[A-Za-z][A-Za-z0-9_]*$"
    description: a key of `rhofit simulate`'s P.yaml (E_Pa, eta_Pa_s, ...) or a nuisance term
  scene: {type: string, enum: [kymograph, strain_energy]}
  scale: {type: string, enum: [log10, lin]}
  lower: {type: number}
  upper: {type: number}
  nominal: {type: number}
  estimate: {enum: [0, 1], description: "1: fitted, 0: fixed at nominal"}
  unit: {type: string}
  description: {type: string}
required: [parameter_id, scene, scale, lower, upper, nominal, estimate]
additionalProperties: false
