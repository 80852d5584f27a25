# The thesis's design problem (problems/thesis_optimum.yaml) with the scatter of a
# hand-made bellow, for tmpopt solve --robust: crease stiffness 10 % (crease to crease and
# between the two crease types, Table 3.3), the resting main-fold angle 2 deg, the sheet
# thickness 5 %. The spreads are this file's assumptions, not measurements.
name: thesis_optimum_scatter
description: Table 2.2 design problem with fabrication scatter (kM, kS 10 %, theta_M0 2 deg, thickness 5 %)
tmp: {N: 10, c: 0.0211, d: 0.0342, l: 0.0399, m: 0.0232, alpha_deg: 30}
crease: {kM_hat: 0.0186, kS_hat: 0.0946, theta_M0_deg: 60, fold_limits_deg: [38, 70], main_fold_factor: 1.0}
jumper:
  attached_mass_kg: [0.017713, 0.017615]
  sheet: {thickness_m: 0.000127, density_kg_m3: 1383.9952, mass_share: 1.0}
  damping_Ns_m: 0.0
  g: 9.81
compression: {folding_ratio: 0.75}
design:
  N: [6, 10]
  c: [0.020, 0.040]
  d: [0.020, 0.040]
  l: [0.020, 0.040]
  m: [0.020, 0.040]
  alpha_deg: [30, 70]
objective: airtime
scatter:
  scenarios: 16
  samples: 2000
  seed: 0
  # One scenario in 16 may leave the extension limit (solver.max_fold_state) instead of
  # holding every jumper back: 4 % of the nominal optimum's Monte Carlo jumpers go beyond
  # it (docs/robust.md).
  discard: 1
  parameters:
    crease.kM_hat: {relative_sd: 0.10}
    crease.kS_hat: {relative_sd: 0.10}
    crease.theta_M0_deg: {sd: 2.0}
    jumper.sheet.thickness_m: {relative_sd: 0.05}
