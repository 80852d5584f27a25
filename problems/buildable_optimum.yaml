# The thesis problem (problems/thesis_optimum.yaml: Table 2.2 bounds, Appendix C masses,
# Table 2.3 creases) with a slenderness limit, so that the optimum is a bellow that can be
# built. Chapter 3: the N = 10, alpha = 30 deg optimum buckled under compression (its
# slenderness, rest height over the footprint's depth, is 12.0); the same cell with N = 8
# (9.6) and the alpha = 50 deg linear TMP (2.2) did not. 10.5 lies between them.
name: buildable_optimum
description: thesis design problem with design.max_slenderness 10.5 (the N = 10 build buckled, the N = 8 did not)
tmp: {N: 8, c: 0.0211, d: 0.0342, l: 0.0399, m: 0.0232, alpha_deg: 30}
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
  max_slenderness: 10.5
objective: airtime
