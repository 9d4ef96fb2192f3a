# rhofit pipeline configuration. Every key is validated against
# workflow/schemas/config.schema.yaml.

# the cell sheet (one row per cell, columns in config/README.md): the shipped synthetic
# cohort's (written by rule synthetic_cohort / `rhofit synth`); point it at your own sheet,
# e.g. config/cells.tsv
cells: data/synthetic/cells.tsv
# conditions the sheet may use, in the order of the figures
conditions: [3T3, zyxin_null, rescue]
# synthetic positive controls the sheet may also use: cells drawn from another rheology (the
# shipped cohort's kv_control, Kelvin-Voigt cells). Fitted, compared (results/
# model_comparison.parquet) and pooled like any cell, but left out of the conditions'
# boxplots, tests and flow figure; [] for none
controls: [kv_control]
# known truth of the cells (the synthetic cohort); "" for experimental data
truth: data/synthetic/truth.parquet

fit:
  # parameter table (PEtab-like): what is fitted, scale, bounds, nominal values
  parameters: config/parameters.tsv
  # Nelder-Mead starts per cell: the nominal point, then random points
  n_starts: 4
  # seed of the multistart; every cell gets its own SeedSequence child (spawn_key from its id)
  seed: 20170619
  # random starts are drawn uniformly within this many decades of the nominal point
  start_spread_decades: 1.0
  # Nelder-Mead: initial simplex edge (decades), tolerances in decades and in chi-square
  # units of f = n log(RSS/n), evaluations per dimension
  simplex_step_decades: 0.3
  xatol_decades: 1.0e-3
  fatol: 1.0e-3
  maxfev_per_dim: 400
  # stop the multistart once two starts reach the lowest f within this (chi-square units of
  # f); 0: every start runs. Off by default: on the shipped zyxin_null_k02 the nominal start
  # and the first random one agree on a local optimum 1.7 above the best, which only the
  # third and fourth starts find
  starts_agree: 0
  # when a profile, the Hessian's differences or a fit without a term meets an f lower than
  # the estimate's (by more than 0.05), restart the local search there, adopt the better
  # optimum and compute its intervals again: at most this many times (0: never; the better
  # point is then named in the status)
  max_repairs: 3
  # an isolated outlying point (a trace's frame far from both its neighbourhoods, a mark far
  # from its path; at most 3, Bonferroni at misfit_alpha): exclude it from the fit (named in
  # the status, the diagnostics and the residuals table) or keep it (named only)
  outliers: exclude
  # widen the intervals by the residuals' own correlation (a sandwich covariance,
  # docs/fitting.md): of a misfit only (misfit), of every fit (always) or never
  widen: misfit
  # relative accuracy of the exact solver inside the objective
  solver_tol: 1.0e-5
  # profile likelihoods (intervals, identifiability); false for a quick look
  profiles: true
  # confidence level of the intervals
  level: 0.95
  # steps of a profile walk on each side, at most
  profile_max_steps: 12
  # identifiable: the 95 % profile interval closes on both sides (not by another coordinate's
  # bound) and spans at most this factor; wider, the data bound the quantity but do not
  # measure it (practically non-identifiable, interval kept)
  identifiable_max_ratio: 2.0
  # an estimate within this many decades of a bound (its coordinate's, or a physical
  # parameter's in the table) is at the bound: status at_bound, open interval on that side
  bound_margin: 0.01
  # every fit ends: wall-time budget of one fit and of one objective evaluation (s); a fit
  # that hits either ends with status time_limit and the best point it had seen
  time_budget_s: 300
  evaluation_budget_s: 30
  # error model: ar1 (AR(1) errors along each marked path and in time along a strain-energy
  # trace, rho estimated from the residuals, generalised least squares) or iid
  error_model: ar1
  # a fit that does not beat the model without motion (kymograph) or without a light
  # response (strain energy) at this level is no_signal; whitened residuals whose lag-1
  # correlation or runs test are significant at this level mark a misfit
  signal_alpha: 0.01
  misfit_alpha: 0.01
  # The data fix only combinations of the parameters (docs/model.md): kymographs see
  # tau = eta/E, ell = sqrt(c eta/gamma), sigma/gamma and the time constants; strain
  # energy (lp fixed) sees tau and sigma^2/E. One parameter per scene sets the absolute
  # scale of the rest. Default: the activation stress of kymograph cells is the same in
  # every condition (the seed argues zyxin does not change myosin activity), and the
  # strain-energy cells have the seed's E.
  scale:
    kymograph: {parameter: sigma_act_Pa, value: 5000}
    strain_energy: {parameter: E_Pa, value: 2300}
  # penetration length of the strain-energy scene: fixed (lp_um of the parameter table) or
  # banerjee_marchetti (from E with seed eq. 1.26-1.27; then E is no longer a scale choice)
  lp: fixed
  # how long the background stress has acted before a record's t = 0 (s; .inf: its steady
  # state, which exists on glass but not on a substrate, where a Maxwell fluid on springs
  # creeps for ever), unless the sheet's history_s column says otherwise; 0 is the seed's
  # start from rest. Defaults: kymograph cells long adhered on glass; strain-energy cells
  # 6 h on the gel before the record (about 4 Maxwell times of the seed's fit)
  history_s: {kymograph: .inf, strain_energy: 21600}
  # what the strain-energy trace measures: coupling (the energy of the whole coupling
  # spring kN, adhesion in series with the substrate) or substrate (the substrate's share,
  # what traction-force microscopy sees: W l_sub^2 / l_p^2 with seed eq. 1.26-1.27)
  strain_energy: coupling

comparison:
  # Which rheology do the data support? Each cell of these scenes is fitted with each of these
  # rheologies (rhofit.fit.compare; the Maxwell row is the cell's fit): log-likelihood, AICc,
  # BIC, Akaike weights, nested likelihood ratios, backflow ratios (docs/rheologies.md).
  # Strain-energy traces are left out by default: the solver of the non-Maxwell rheologies
  # on springs is 17-55x slower than the Maxwell one (it lacks the closed-form elastic part).
  # sls is left out by default: after an infinite history (the kymographs' default) the
  # solid starts at rest while a Maxwell fluid starts in steady contraction, so Maxwell is no
  # limit of it there (docs/rheologies.md); add it for cells with a finite history_s. burgers
  # (Maxwell in series with a Kelvin-Voigt element) is left out by default for its cost: it
  # about doubles the comparison's (benchmarks/compare/ of a run); add it to ask
  # whether a second, retarded element is needed.
  models: [elastic, kelvin_voigt, maxwell]
  scenes: [kymograph]
  # intervals of the other models' parameters (results/model_parameters.parquet), at the
  # level and threshold of the Maxwell profiles: wald (from the Gauss-Newton Hessian, ~2
  # evaluations per coordinate; on Kelvin-Voigt cells of the seed's design as good a cover
  # of the truth as profiles, bench/bench_model_intervals.py), profile (the Maxwell fit's
  # profiles; about doubles the comparison's cost) or none
  intervals: wald

verification:
  # true: a coarse sweep of resolutions; false: the full sweep of the report (its time is in
  # benchmarks/verification.tsv of a run)
  quick: false
  # timing repeats per resolution, within 1 s per resolution; the report keeps the minimum
  # (the machine is shared)
  repeats: 5

# The seed's 2D half cell (Suppl. Note Fig. 5-6; rule twod_flow): a rectangle 0 < x < Lx,
# |y| < Ly, Newtonian inside the activation region x < l0, Maxwell outside, fixed at
# x = Lx and y = +-Ly, open at x = 0. Parameters: the seed's 3T3 fit.
twod:
  E_Pa: 2300
  eta_Pa_s: 6.8e+6
  gamma_Pa_s_per_um2: 3.0e+4
  Lx_um: 30
  Ly_um: 15
  l0_um: 5
  # one activation (the protocol of the seed's network runs: exponential ramps of 70 s)
  pulse: {t_on_s: 300, t_off_s: 1200, sigma_act_Pa: 5000, tau_act_s: 70, tau_rel_s: 70}
  record_s: 2400
  # element size (um) and time step (s) of the finite elements
  h_um: 1.0
  dt_s: 4.0
  # width of the flow box next to the activation region (um)
  box_width_um: 3.0

# The seed's discrete cable-Maxwell network (rules network_kymograph, network_background,
# verification_network). Links: the seed's cables (slack in compression) and their linear
# twin (springs); parameters from the continuum by the seed's mapping (README).
network:
  # kymograph cell whose fit drives the fibre kymograph (Fig. 4h); auto: the first 3T3 cell
  cell: auto
  # the cell is 2 L long (L of the cell sheet) and this wide (um); lattice spacing (um)
  width_um: 20
  spacing_um: 1.0
  # background network relative to the fibres (stiffness, viscosity): the seed gives no
  # numbers; 1 % keeps the fibre the load-bearing bar the 1D model describes
  background_E: 0.01
  background_eta: 0.001
  record_every_s: 10
  # fibres in a passive versus a contractile background (Fig. 3e,f): seed parameters,
  # fibres at y, ends held; activated rectangle |x| < region[0], |y| < region[1]; the
  # background's dipoles are scaled by background_E (the fibres' active strain). At
  # 5 kPa (active strain sigma/E > 1) the activated background implodes and drags the
  # outer fibres onto the middle one (10 um) in a run of minutes; 1 kPa shows the pinching.
  # the seed's Fig. 3d: a uniform network against its continuum twin (the 2D model of the
  # section twod, with the lattice's elastic constants); the twod pulse at this stress
  calibration:
    sigma_act_Pa: 1000
    spacing_um: 1.5
    record_every_s: 20
  background:
    links: cable
    E_Pa: 2300
    eta_Pa_s: 6.8e+6
    gamma_Pa_s_per_um2: 3.0e+4
    background_E: 0.2
    background_eta: 0.02
    Lx_um: 25
    Ly_um: 10
    fibres_y_um: [-5, 0, 5]
    region_um: [5, 7.5]
    spacing_um: 1.0
    pulse: {t_on_s: 60, t_off_s: 660, sigma_act_Pa: 1000, tau_act_s: 70, tau_rel_s: 70}
    record_s: 900
    record_every_s: 30

synthetic:
  # seed of the synthetic cohort (rule synthetic_cohort, `rhofit synth`); the shipped data
  # were made with this seed
  seed: 20170619
  # marked paths per kymograph and points per path (the seed marked 10 x 13)
  paths_per_kymograph: 10
  points_per_path: 13
