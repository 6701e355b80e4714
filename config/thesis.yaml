# The thesis's example robot (appendix A): P = 1, M = L = 2, F = 0.5, centres of mass at
# half length, pelvis, thighs and shanks of mass m0 = 1 and feet of m0/2 (total 6 m0).
# Units: metres, kilograms, seconds. This file is embedded in the binaries as the default.
name: thesis_biped
geometry:
  pelvis_half_width: 1.0   # P
  thigh_length: 2.0        # M
  shank_length: 2.0        # L
  foot_length: 0.5         # F
  thigh_com: 1.0           # m, from the hip
  shank_com: 1.0           # l, from the knee
  foot_com: 0.25           # f, from the ankle
masses: {pelvis: 1.0, thigh: 1.0, shank: 1.0, foot: 0.5}
gravity: 9.80665
axis_convention: chained   # or: thesis (the appendix algorithm: the CLI only, `biped fk --convention thesis`)
joints: [right_hip_pitch, right_hip_roll, right_knee, right_ankle,
         left_hip_pitch, left_hip_roll, left_knee, left_ankle]
