$schema: "https://json-schema.org/draft/2020-12/schema"
description: rhofit pipeline configuration (config/config.yaml)
type: object
properties:
  cells: {type: string}
  truth: {type: string}
  conditions:
    type: array
    items: {type: string}
    minItems: 1
  controls:
    type: array
    items: {type: string}
    default: []
  fit:
    type: object
    properties:
      parameters: {type: string}
      n_starts: {type: integer, minimum: 1}
      seed: {type: integer, minimum: 0}
      start_spread_decades: {type: number, exclusiveMinimum: 0}
      simplex_step_decades: {type: number, exclusiveMinimum: 0}
      xatol_decades: {type: number, exclusiveMinimum: 0}
      fatol: {type: number, exclusiveMinimum: 0}
      maxfev_per_dim: {type: integer, minimum: 10}
      starts_agree: {type: number, minimum: 0, description: "stop the multistart once two starts reach the best f within this; 0: every start runs"}
      max_repairs: {type: integer, minimum: 0, description: "restarts from a better point a profile, the Hessian or a test meets, at most; 0: none (the better point named in the status)"}
      outliers: {enum: [exclude, keep], description: "an isolated outlying point: excluded from the fit (named) or kept (named only)"}
      widen: {enum: [misfit, always, never], description: "sandwich widening of the intervals: of a misfit fit, of every fit, or never"}
      solver_tol: {type: number, exclusiveMinimum: 0, maximum: 0.1}
      profiles: {type: boolean}
      level: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      profile_max_steps: {type: integer, minimum: 1}
      identifiable_max_ratio: {type: number, exclusiveMinimum: 1}
      scale:
        type: object
        properties:
          kymograph:
            type: object
            properties:
              parameter: {enum: [E_Pa, eta_Pa_s, gamma_Pa_s_per_um2, sigma_act_Pa, sigma_rel_Pa, sigma_out_Pa]}
              value: {type: number, exclusiveMinimum: 0}
            required: [parameter, value]
          strain_energy:
            type: object
            properties:
              parameter: {enum: [E_Pa, eta_Pa_s, sigma_out_Pa]}
              value: {type: number, exclusiveMinimum: 0}
            required: [parameter, value]
      lp: {enum: [fixed, banerjee_marchetti]}
      history_s:
        type: object
        description: background stress's history before t = 0 per scene (s, or .inf)
        properties:
          kymograph: {type: number, minimum: 0}
          strain_energy: {type: number, minimum: 0}
        additionalProperties: false
      strain_energy: {enum: [coupling, substrate]}
      bound_margin: {type: number, minimum: 0}
      time_budget_s: {type: number, exclusiveMinimum: 0}
      evaluation_budget_s: {type: number, exclusiveMinimum: 0}
      error_model: {enum: [ar1, iid]}
      signal_alpha: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      misfit_alpha: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
    additionalProperties: false
  comparison:
    type: object
    properties:
      models:
        type: array
        items: {type: string, enum: [elastic, kelvin_voigt, sls, maxwell, burgers]}
        minItems: 1
        uniqueItems: true
        contains: {const: maxwell}
        description: "the rheologies fitted to each cell (maxwell is the cell's own fit)"
      scenes:
        type: array
        items: {type: string, enum: [kymograph, strain_energy]}
        uniqueItems: true
        description: "the scenes whose cells are compared (empty: no comparison)"
      intervals:
        enum: [wald, profile, none]
        default: wald
        description: "the other models' intervals: Wald (Gauss-Newton Hessian), profiles, none"
    required: [models, scenes]
    additionalProperties: false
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
  twod:
    type: object
    properties:
      E_Pa: {type: number, exclusiveMinimum: 0}
      eta_Pa_s: {type: number, exclusiveMinimum: 0}
      gamma_Pa_s_per_um2: {type: number, exclusiveMinimum: 0}
      Lx_um: {type: number, exclusiveMinimum: 0}
      Ly_um: {type: number, exclusiveMinimum: 0}
      l0_um: {type: number, exclusiveMinimum: 0}
      pulse: {type: object}
      record_s: {type: number, exclusiveMinimum: 0}
      h_um: {type: number, exclusiveMinimum: 0}
      dt_s: {type: number, exclusiveMinimum: 0}
      box_width_um: {type: number, exclusiveMinimum: 0}
    required: [E_Pa, eta_Pa_s, gamma_Pa_s_per_um2, Lx_um, Ly_um, l0_um, pulse, record_s,
               h_um, dt_s, box_width_um]
    additionalProperties: false
  network:
    type: object
    properties:
      cell: {type: string, minLength: 1}
      width_um: {type: number, exclusiveMinimum: 0}
      spacing_um: {type: number, exclusiveMinimum: 0}
      background_E: {type: number, exclusiveMinimum: 0}
      background_eta: {type: number, exclusiveMinimum: 0}
      record_every_s: {type: number, exclusiveMinimum: 0}
      calibration:
        type: object
        properties:
          sigma_act_Pa: {type: number, exclusiveMinimum: 0}
          spacing_um: {type: number, exclusiveMinimum: 0}
          record_every_s: {type: number, exclusiveMinimum: 0}
        required: [sigma_act_Pa, spacing_um, record_every_s]
        additionalProperties: false
      background:
        type: object
        properties:
          links: {type: string, enum: [cable, spring]}
          E_Pa: {type: number, exclusiveMinimum: 0}
          eta_Pa_s: {type: number, exclusiveMinimum: 0}
          gamma_Pa_s_per_um2: {type: number, exclusiveMinimum: 0}
          background_E: {type: number, exclusiveMinimum: 0}
          background_eta: {type: number, exclusiveMinimum: 0}
          Lx_um: {type: number, exclusiveMinimum: 0}
          Ly_um: {type: number, exclusiveMinimum: 0}
          fibres_y_um: {type: array, items: {type: number}, minItems: 1}
          region_um: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 2,
                      maxItems: 2}
          spacing_um: {type: number, exclusiveMinimum: 0}
          pulse: {type: object}
          record_s: {type: number, exclusiveMinimum: 0}
          record_every_s: {type: number, exclusiveMinimum: 0}
        required: [links, E_Pa, eta_Pa_s, gamma_Pa_s_per_um2, background_E, background_eta, Lx_um,
                   Ly_um, fibres_y_um, region_um, spacing_um, pulse, record_s, record_every_s]
        additionalProperties: false
    required: [cell, width_um, spacing_um, background_E, background_eta, record_every_s,
               calibration, background]
    additionalProperties: false
required: [cells, conditions, fit, comparison, verification, synthetic, twod, network]
