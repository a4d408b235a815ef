# 1/4 bogie that reproduces the seed paper's two vehicle frequencies, 220.9 Hz and 3.82 Hz
# ("Dynamic effect of high speed railway traffic loads on the ballast track settlement", §4).
# Source: derived ("Derived 1/4 bogie that reproduces the paper's two
# frequencies"); the paper publishes the frequencies, not these inputs.
#   sprung bounce: sqrt(k1 / m_s) / 2 pi = sqrt(4.39e6 / 7600) / 2 pi = 3.82 Hz
#   wheel on the rail: Hertz flexibility G = 3.79e-8 m/N^(2/3), C_H = G^(-3/2) = 1.356e11 N/m^1.5,
#   linearised at the static load (900 + 7600) kg x 9.81 = 83.4 kN: k_H = 1.5 C_H^(2/3) F^(1/3)
#   = 1.73e9 N/m -> 220.9 Hz.
# The primary damping is NOT published: 36.5 kN s/m is a value that has been used (about 10 %
# of critical for the 3.82 Hz mode). Override it with vehicle.primary_damping_ns_per_m.
# This preset defines only the 1/4 bogie (and so the moving force and moving mass with the
# same 83.4 kN load); bogie and car-body models need the ice3 preset.
name: paper-quarter-bogie
source: "derived to reproduce the paper's 220.9 Hz and 3.82 Hz; c1 unpublished"
wheel_radius_m: 0.46
hertz_coefficient_n_per_m1_5: 1.356e+11
quarter_bogie:
  wheel_mass_kg: 900.0
  sprung_mass_kg: 7600.0
  primary_stiffness_n_per_m: 4.39e+6
  primary_damping_ns_per_m: 3.65e+4   # unpublished, see above
  carried_load_n: 0.0
