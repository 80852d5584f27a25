# Section 2.5 (Eq. 2.15, Table 2.5): design a TMP whose force-displacement curve is as close
# as possible to an ideal linear spring with the nonlinear TMP's final force and displacement.
# The reference is the nonlinear TMP as built (Table 3.4, N = 8, alpha = 30 deg) compressed to
# folding ratio 0.75 (Appendix C); the linear TMP gets weak sub-folds and stiff main folds.
name: linear_fit
description: Linear TMP fitted to the ideal spring of the N=8 nonlinear TMP at FR 0.75 (Eq. 2.15)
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
linear_fit:
  kM_hat: 0.0946        # Section 2.5: stiff main folds [N/rad]
  kS_hat: 0.0186        # ... and weak sub-folds
  samples: 2000         # equally spaced displacements from 0 to the final one, both included
  norm: l1              # Eq. 2.15; or l2, linf
  # final_displacement_m: 0.110   # default: the reference's own compression (Section 2.5)
  min_fold_state: 0.05  # the linear TMP's sin(theta_M) at the final displacement stays above
