# Written by tmpopt scatter from problems/nonlinear_jumper.yaml: 8 jumpers, declared + rest_angle.
# crease.kM_hat: scatter not told apart from zero (95 % upper limit 0.191): written as 0.
name: nonlinear_jumper_measured_scatter
description: 'Table 3.4 nonlinear TMP (N=8, alpha=30 deg), Appendix C masses, no damping;
  scatter measured: 8 jumpers, declared + rest_angle'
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
  damping_Ns_m: 0.0
  g: 9.81
compression:
  folding_ratio: 0.75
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
scatter:
  parameters:
    crease.kM_hat:
      relative_sd: 0.0
    crease.kS_hat:
      relative_sd: 0.100925
    crease.theta_M0_deg:
      sd: 1.660248
