# The linear jumper of the jump experiments (Section 3.3): released from a compression of
# 0.110 m. Its measured jumps are problems/data/linear_jumper_jumps.csv (Table 3.7).
# The "linear" TMP jumper as built and tested (Table 3.4, revised to N = 8, alpha = 50 deg):
# weak sub-folds, stiff main-folds. Appendix C masses; bounds of Table 2.2.
name: linear_jumper_110mm
description: Table 3.4 linear TMP (N=8, alpha=50 deg), Appendix C masses, released from 0.110 m as in the jump experiments (Section 3.3), no damping
tmp: {N: 8, c: 0.0340, d: 0.0216, l: 0.0317, m: 0.0391, alpha_deg: 50}
crease: {kM_hat: 0.0946, kS_hat: 0.0186, theta_M0_deg: 60, fold_limits_deg: [38, 70], main_fold_factor: 1.0}
jumper:
  attached_mass_kg: [0.017713, 0.017615]
  sheet: {thickness_m: 0.000127, density_kg_m3: 1383.9952, mass_share: 1.0}
  damping_Ns_m: 0.0
  g: 9.81
compression: {displacement_m: 0.110}
# The crease stiffness was measured on the tester (Section 3.1.2), but with it the declared
# model cannot be simulated from 0.110 m: the bellow reaches full extension (h = N d) in
# flight and the force law does not hold beyond it. Calibration therefore frees the
# main-fold scale (the main folds carry the jump); the sub-fold stiffness stays as measured.
calibrate: {free: [kM_scale]}
design:
  N: [6, 10]
  c: [0.020, 0.040]
  d: [0.020, 0.040]
  l: [0.020, 0.040]
  m: [0.020, 0.040]
  alpha_deg: [30, 70]
objective: airtime
