# The NSGA-II optimum of Section 2.4 (Table 2.4: N = 10, alpha = 30 deg), with the
# Appendix C masses and Table 2.3 crease stiffness; the default design problem (Table 2.2 bounds).
name: thesis_optimum
description: Table 2.4 NSGA-II optimum (N=10, alpha=30 deg), Appendix C masses, no damping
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
