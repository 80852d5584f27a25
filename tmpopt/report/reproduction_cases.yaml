# The thesis's printed numbers that `tmpopt reproduce` puts beside tmpopt's (data, not code).
# Each case: where it is printed (source), what (case, quantity, unit), the printed value
# (thesis; null where none is printed) and how tmpopt computes it (evaluate: one of the
# evaluators of tmpopt/report/reproduction.py, on a shipped problem file with `updates`
# applied, as `tmpopt --set` would). Every case is evaluated under main-fold factors 1.0 and 0.4.
cases:
- source: Figure 2.2
  case: c=d=l=m=30 mm, alpha=40 deg
  quantity: main-fold crease length
  unit: mm
  thesis: 90.0
  evaluate: crease_length
  problem: figure_2_2.yaml
  fold: main
- source: Figure 2.2
  case: c=d=l=m=30 mm, alpha=40 deg
  quantity: sub-fold crease length
  unit: mm
  thesis: 46.6
  evaluate: crease_length
  problem: figure_2_2.yaml
  fold: sub
- source: Table 2.4
  case: NSGA-II optimum N=10; Appendix C masses, FR 0.75
  quantity: air-time
  unit: s
  thesis: 0.519
  evaluate: jump
  problem: thesis_optimum.yaml
  result: airtime_s
- source: Table 2.4
  case: NSGA-II optimum N=10; Appendix C masses, FR 0.75
  quantity: clearance
  unit: mm
  thesis: 359.7
  evaluate: jump
  problem: thesis_optimum.yaml
  result: clearance_m
  scale: 1000.0
- source: Table 2.4
  case: NSGA-II optimum N=10; Table 2.3 masses (0.02 kg, no sheet), FR 0.75
  quantity: air-time
  unit: s
  thesis: 0.519
  evaluate: jump
  problem: thesis_optimum.yaml
  result: airtime_s
  updates: &id001
    jumper.attached_mass_kg:
    - 0.02
    - 0.02
    jumper.sheet.mass_share: 0.0
- source: Table 2.4
  case: NSGA-II optimum N=10; Table 2.3 masses (0.02 kg, no sheet), FR 0.75
  quantity: clearance
  unit: mm
  thesis: 359.7
  evaluate: jump
  problem: thesis_optimum.yaml
  result: clearance_m
  scale: 1000.0
  updates: *id001
- source: Table 3.9
  case: nonlinear N=8; FR 0.75; C = 0 N s/m
  quantity: air-time
  unit: s
  thesis: 0.531
  evaluate: jump
  problem: nonlinear_jumper.yaml
  result: airtime_s
  updates: &id002
    jumper.damping_Ns_m: 0.0
- source: Table 3.9
  case: nonlinear N=8; FR 0.75; C = 0 N s/m
  quantity: clearance
  unit: mm
  thesis: 359.9
  evaluate: jump
  problem: nonlinear_jumper.yaml
  result: clearance_m
  scale: 1000.0
  updates: *id002
- source: Table 3.11
  case: nonlinear N=8; FR 0.75; C = 0.0657 N s/m
  quantity: air-time
  unit: s
  thesis: 0.495
  evaluate: jump
  problem: nonlinear_jumper.yaml
  result: airtime_s
  updates: &id003
    jumper.damping_Ns_m: 0.0657
- source: Table 3.11
  case: nonlinear N=8; FR 0.75; C = 0.0657 N s/m
  quantity: clearance
  unit: mm
  thesis: 314.8
  evaluate: jump
  problem: nonlinear_jumper.yaml
  result: clearance_m
  scale: 1000.0
  updates: *id003
- source: Table 3.9
  case: nonlinear N=8; u = 0.110 m; C = 0 N s/m
  quantity: air-time
  unit: s
  thesis: 0.531
  evaluate: jump
  problem: nonlinear_jumper.yaml
  result: airtime_s
  updates: &id004
    compression: &id005
      displacement_m: 0.11
    jumper.damping_Ns_m: 0.0
- source: Table 3.9
  case: nonlinear N=8; u = 0.110 m; C = 0 N s/m
  quantity: clearance
  unit: mm
  thesis: 359.9
  evaluate: jump
  problem: nonlinear_jumper.yaml
  result: clearance_m
  scale: 1000.0
  updates: *id004
- source: Table 3.11
  case: nonlinear N=8; u = 0.110 m; C = 0.0657 N s/m
  quantity: air-time
  unit: s
  thesis: 0.495
  evaluate: jump
  problem: nonlinear_jumper.yaml
  result: airtime_s
  updates: &id006
    compression: *id005
    jumper.damping_Ns_m: 0.0657
- source: Table 3.11
  case: nonlinear N=8; u = 0.110 m; C = 0.0657 N s/m
  quantity: clearance
  unit: mm
  thesis: 314.8
  evaluate: jump
  problem: nonlinear_jumper.yaml
  result: clearance_m
  scale: 1000.0
  updates: *id006
- source: Table 3.10
  case: linear N=8; FR 0.75; C = 0 N s/m
  quantity: air-time
  unit: s
  thesis: 0.518
  evaluate: jump
  problem: linear_jumper.yaml
  result: airtime_s
  updates: &id007
    jumper.damping_Ns_m: 0.0
- source: Table 3.10
  case: linear N=8; FR 0.75; C = 0 N s/m
  quantity: clearance
  unit: mm
  thesis: 366.8
  evaluate: jump
  problem: linear_jumper.yaml
  result: clearance_m
  scale: 1000.0
  updates: *id007
- source: Table 3.12
  case: linear N=8; FR 0.75; C = 0.0907 N s/m
  quantity: air-time
  unit: s
  thesis: 0.484
  evaluate: jump
  problem: linear_jumper.yaml
  result: airtime_s
  updates: &id008
    jumper.damping_Ns_m: 0.0907
- source: Table 3.12
  case: linear N=8; FR 0.75; C = 0.0907 N s/m
  quantity: clearance
  unit: mm
  thesis: 293.7
  evaluate: jump
  problem: linear_jumper.yaml
  result: clearance_m
  scale: 1000.0
  updates: *id008
- source: Table 3.10
  case: linear N=8; u = 0.110 m; C = 0 N s/m
  quantity: air-time
  unit: s
  thesis: 0.518
  evaluate: jump
  problem: linear_jumper.yaml
  result: airtime_s
  updates: &id009
    compression: *id005
    jumper.damping_Ns_m: 0.0
- source: Table 3.10
  case: linear N=8; u = 0.110 m; C = 0 N s/m
  quantity: clearance
  unit: mm
  thesis: 366.8
  evaluate: jump
  problem: linear_jumper.yaml
  result: clearance_m
  scale: 1000.0
  updates: *id009
- source: Table 3.12
  case: linear N=8; u = 0.110 m; C = 0.0907 N s/m
  quantity: air-time
  unit: s
  thesis: 0.484
  evaluate: jump
  problem: linear_jumper.yaml
  result: airtime_s
  updates: &id010
    compression: *id005
    jumper.damping_Ns_m: 0.0907
- source: Table 3.12
  case: linear N=8; u = 0.110 m; C = 0.0907 N s/m
  quantity: clearance
  unit: mm
  thesis: 293.7
  evaluate: jump
  problem: linear_jumper.yaml
  result: clearance_m
  scale: 1000.0
  updates: *id010
- source: Table 3.5
  case: nonlinear N=8; u = 0.110 m
  quantity: energy ratio to ideal linear spring
  unit: '-'
  thesis: 1.12
  evaluate: force_curve
  problem: nonlinear_jumper.yaml
  result: energy_ratio_to_ideal
  updates: &id011
    compression: *id005
  note: thesis value is experimental
- source: Table 3.5
  case: nonlinear N=8; u = 0.110 m
  quantity: stored energy
  unit: J
  thesis: 0.000363
  evaluate: force_curve
  problem: nonlinear_jumper.yaml
  result: stored_energy_J
  updates: *id011
  note: thesis prints 'Nm' and an experimental value; it differs by ~1000x
- source: Table 3.5
  case: linear N=8; u = 0.110 m
  quantity: energy ratio to ideal linear spring
  unit: '-'
  thesis: 1.02
  evaluate: force_curve
  problem: linear_jumper.yaml
  result: energy_ratio_to_ideal
  updates: *id011
  note: thesis value is experimental
- source: Table 3.5
  case: linear N=8; u = 0.110 m
  quantity: stored energy
  unit: J
  thesis: 0.000334
  evaluate: force_curve
  problem: linear_jumper.yaml
  result: stored_energy_J
  updates: *id011
  note: thesis prints 'Nm' and an experimental value; it differs by ~1000x
- source: Figure 3.7 / DESIGN.md
  case: nonlinear N=8
  quantity: force at u = 0.110 m
  unit: N
  thesis: null
  evaluate: force_curve
  problem: nonlinear_jumper.yaml
  result: final_force_N
  updates: *id011
  note: no printed value
- source: Figure 3.7 / DESIGN.md
  case: linear N=8
  quantity: force at u = 0.110 m
  unit: N
  thesis: null
  evaluate: force_curve
  problem: linear_jumper.yaml
  result: final_force_N
  updates: *id011
  note: no printed value
- source: Eq. 3.6-3.8, Table 3.3
  case: nonlinear N=8; eta = 0.878 (PALEO, 110 mm)
  quantity: equivalent damping C
  unit: N s/m
  thesis: 0.0657
  evaluate: equivalent_damping
  problem: nonlinear_jumper.yaml
  efficiency: 0.878
  updates: *id011
  note: k = F(0.110 m) / 0.110 m
- source: Eq. 3.6-3.8, Table 3.3
  case: linear N=8; eta = 0.878 (PALEO, 110 mm)
  quantity: equivalent damping C
  unit: N s/m
  thesis: 0.0907
  evaluate: equivalent_damping
  problem: linear_jumper.yaml
  efficiency: 0.878
  updates: *id011
  note: the thesis gives no efficiency for the linear TMP; 0.878 is the nonlinear one
- source: Section 3.2
  case: nonlinear N=8
  quantity: PET sheet weight
  unit: N
  thesis: 0.17
  evaluate: sheet_weight
  problem: nonlinear_jumper.yaml
  note: Appendix C sheet mass
- source: Section 3.2
  case: linear N=8
  quantity: PET sheet weight
  unit: N
  thesis: 0.12
  evaluate: sheet_weight
  problem: linear_jumper.yaml
  note: Appendix C sheet mass
