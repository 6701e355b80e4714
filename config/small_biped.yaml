# A small hobby-servo biped, about 0.35 m tall standing (pelvis block with battery and
# controller, two 4-servo legs). Masses include the servos mounted at each link's top.
name: small_biped
geometry:
  pelvis_half_width: 0.045
  thigh_length: 0.105
  shank_length: 0.105
  foot_length: 0.085
  thigh_com: 0.040         # hip-roll servo sits near the hip
  shank_com: 0.045
  foot_com: 0.035
masses: {pelvis: 0.62, thigh: 0.145, shank: 0.095, foot: 0.060}
gravity: 9.80665
axis_convention: chained
joints: [r_hip_pitch, r_hip_roll, r_knee, r_ankle,
         l_hip_pitch, l_hip_roll, l_knee, l_ankle]
# About each link's CoM, in the link frame (kg m^2): boxes of the link's size and mass.
inertia:
  pelvis: {ixx: 4.2e-4, iyy: 6.1e-4, izz: 7.9e-4}
  thigh:  {ixx: 1.6e-4, iyy: 1.5e-4, izz: 3.0e-5}
  shank:  {ixx: 1.0e-4, iyy: 9.5e-5, izz: 2.0e-5}
  foot:   {ixx: 4.5e-5, iyy: 2.5e-5, izz: 6.0e-5}
joint_limits:
  hip_pitch: [-1.57, 1.57]
  hip_roll: [-0.6, 0.6]
  knee: [-2.3, 0.0]        # the knee bends backwards: negative pitch
  ankle: [-1.0, 1.0]
  effort: 2.5              # N m, a 25 kg cm servo
  velocity: 6.0            # rad/s
