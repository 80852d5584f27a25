# The bellow of Figure 2.2 (c = d = l = m = 30 mm, N = 8, alpha = 40 deg,
# kM_hat = kS_hat = 0.005 N/rad), compressed to folding ratio 0.75 as in Section 2.3.
# Masses are those of Table 2.3 (0.02 kg each, no sheet mass).
name: figure_2_2
description: Figure 2.2 force-displacement example with equal crease stiffness
tmp: {N: 8, c: 0.030, d: 0.030, l: 0.030, m: 0.030, alpha_deg: 40}
crease: {kM_hat: 0.005, kS_hat: 0.005, theta_M0_deg: 60, fold_limits_deg: [38, 70], main_fold_factor: 1.0}
jumper:
  attached_mass_kg: [0.02, 0.02]
  sheet: {mass_share: 0.0}
compression: {folding_ratio: 0.75}
