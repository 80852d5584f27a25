# Written by tmpopt calibrate from problems/nonlinear_jumper_110mm.yaml: viscous_damping.
name: nonlinear_jumper_110mm_calibrated
description: 'Table 3.4 nonlinear TMP (N=8, alpha=30 deg), Appendix C masses, released
  from 0.110 m as in the jump experiments (Section 3.3), no damping; calibrated: viscous_damping'
tmp:
  N: 8
  c: 0.0211
  d: 0.0342
  l: 0.0399
  m: 0.0232
  alpha_deg: 30
crease:
  kM_hat: 0.0186
  kS_hat: 0.0946
  theta_M0_deg: 60
  fold_limits_deg:
  - 38
  - 70
  main_fold_factor: 1.0
jumper:
  attached_mass_kg:
  - 0.017713
  - 0.017615
  sheet:
    thickness_m: 0.000127
    density_kg_m3: 1383.9952
    mass_share: 1.0
  damping_Ns_m: 0.09568931153268526
  g: 9.81
compression:
  displacement_m: 0.11
calibrate:
  free: []
design:
  N:
  - 6
  - 10
  c:
  - 0.02
  - 0.04
  d:
  - 0.02
  - 0.04
  l:
  - 0.02
  - 0.04
  m:
  - 0.02
  - 0.04
  alpha_deg:
  - 30
  - 70
objective: airtime
