# ICE3 / AVE S103 (Siemens Velaro E), ONE car as a 3D multibody system — SI units, full width.
# Source: J.M. Goicolea, "Simplified mechanical description of AVE S-103 - ICE3 Velaro E",
#         Universidad Politecnica de Madrid, 2014: masses, pitch inertias, vertical primary and
#         secondary suspension, wheelbase, bogie centre distance, car lengths (the same numbers
#         as the 2D preset ice3.yaml; a test holds them equal).
# Source: S. Iwnicki, "Manchester benchmarks for rail vehicle simulation", Vehicle System
#         Dynamics 30 (1998) 295-313 (vehicle 1, a passenger coach on two bogies): the 3D
#         quantities the first source does not give (roll and yaw inertias, lateral and
#         longitudinal suspension, spring spacing and heights), taken as proportions or typical
#         values — marked "benchmark" below.
# Source: ICE 3 / Velaro E data sheets (car width 2950 mm, height 3890 mm above rail, floor
#         1250 mm above rail, 920 mm wheels), for the heights.
# Not in any source and marked: "assumed" (an engineering choice, with the range in which the
# published values of comparable high-speed cars lie) or "derived" (computed from the numbers
# above, the formula given).  docs/vehicle3d.md lists every value with its range.
# Axes: x forward, y to the right, z down; heights are above the top of the rail.
name: ice3-3d
source: "Goicolea J.M., Simplified mechanical description of AVE S-103 - ICE3 Velaro E, UPM 2014; Iwnicki S., Manchester benchmarks for rail vehicle simulation, VSD 30 (1998); ICE 3 / Velaro E data sheets"
wheel_radius_m: 0.46            # nominal rolling radius (920 mm wheel), as in ice3.yaml
bogie_centre_distance_m: 17.375
default_car: 2                  # the car the builder takes unless told: an intermediate car
# assumed, per bogie: torsion-bar anti-roll device between bogie frame and carbody (the ICE 3
# bogie has one; its stiffness is not published): 2.5 MN m/rad, range 1.0-3.5 MN m/rad for
# high-speed cars with air springs.
anti_roll_bar_stiffness_n_m_per_rad: 2.5e+6
wheelset:
  mass_kg: 1800.0
  # derived: benchmark wheelset roll inertia 1120 kg m^2 for 1813 kg, scaled by mass; 1000-1200
  roll_inertia_kg_m2: 1100.0
bogie:
  mass_kg: 3500.0
  pitch_inertia_kg_m2: 1715.0   # source also quotes 1372 kg m^2 for some bogies (as ice3.yaml)
  # derived: benchmark bogie frame roll inertia 1722 kg m^2 for 2615 kg, scaled by mass (x 3500/2615);
  # range 1700-2600
  roll_inertia_kg_m2: 2300.0
  # derived: a flat frame has I_zz ~ I_xx + I_yy = 2300 + 1715 (the benchmark frame: 3067 against
  # 1722 + 1476 = 3198); range 3000-4500
  yaw_inertia_kg_m2: 4000.0
  wheelbase_m: 2.5
  cog_height_m: 0.60            # benchmark: bogie frame centre of gravity 0.6 m; range 0.5-0.7
primary:                        # one axle box (two per axle), as in ice3.yaml
  vertical_stiffness_n_per_m: 1.2e+6      # Goicolea 2014
  vertical_damping_ns_per_m: 1.0e+4       # Goicolea 2014
  lateral_stiffness_n_per_m: 3.69e+6      # benchmark; coil-spring axle guidance 1-10 MN/m
  lateral_damping_ns_per_m: 0.0           # assumed: no lateral primary damper
  longitudinal_stiffness_n_per_m: 3.139e+7  # benchmark; 10-40 MN/m for guided axle boxes
  longitudinal_damping_ns_per_m: 0.0      # assumed: no longitudinal primary damper
  lateral_semi_spacing_m: 1.0             # benchmark: axle boxes 2.0 m apart; range 0.95-1.05
  height_m: 0.46                          # assumed: at axle height (springs on the axle boxes)
secondary:                      # one air spring (two per bogie), as in ice3.yaml
  vertical_stiffness_n_per_m: 3.5e+5      # Goicolea 2014
  vertical_damping_ns_per_m: 2.0e+4       # Goicolea 2014
  lateral_stiffness_n_per_m: 1.6e+5       # benchmark 0.16 MN/m; air springs 0.12-0.25 MN/m
  # benchmark: lateral damper 32 kN s/m per bogie, shared here between its two air springs
  lateral_damping_ns_per_m: 1.6e+4
  longitudinal_stiffness_n_per_m: 1.6e+5  # benchmark: air-spring shear, equal to the lateral
  longitudinal_damping_ns_per_m: 0.0      # assumed: yaw dampers left out (see docs)
  lateral_semi_spacing_m: 1.0             # assumed: air springs 2.0 m apart; range 0.95-1.25
  # assumed: effective height of the air spring, between bogie frame top and carbody underframe
  # (floor 1.25 m above rail); range 0.9-1.1
  height_m: 1.0
# Per car: Goicolea's body masses and pitch inertias (cars 4, 5 lighter; car 8 taken equal to car 1
# as in ice3.yaml).  derived: roll inertia = mass x (1.33 m)^2, the benchmark carbody's radius of
# gyration (sqrt(56800 / 32000)); range x0.8-1.4 (a uniform 2.95 m x 3.0 m box gives x0.83).
# derived: yaw inertia = pitch inertia (a slender body: I_zz - I_yy = m (b^2 - h^2) / 12 with
# width b = 2.95 m and body section height h ~ 3.0 m is -0.3 %).
# assumed: carbody centre of gravity 1.70 m above rail (floor 1.25 m, roof 3.89 m, traction
# equipment under the floor); range 1.5-2.0 (the benchmark coach: 2.0 m).
cars:
  - {name: "1 end car", length_m: 25.835, body_mass_kg: 47800.0, body_pitch_inertia_kg_m2: 1957888.0, body_roll_inertia_kg_m2: 84600.0, body_yaw_inertia_kg_m2: 1957888.0, body_cog_height_m: 1.70}
  - {name: "2", length_m: 24.775, body_mass_kg: 47800.0, body_pitch_inertia_kg_m2: 1957888.0, body_roll_inertia_kg_m2: 84600.0, body_yaw_inertia_kg_m2: 1957888.0, body_cog_height_m: 1.70}
  - {name: "3", length_m: 24.775, body_mass_kg: 47800.0, body_pitch_inertia_kg_m2: 1957888.0, body_roll_inertia_kg_m2: 84600.0, body_yaw_inertia_kg_m2: 1957888.0, body_cog_height_m: 1.70}
  - {name: "4", length_m: 24.775, body_mass_kg: 41200.0, body_pitch_inertia_kg_m2: 1687552.0, body_roll_inertia_kg_m2: 72900.0, body_yaw_inertia_kg_m2: 1687552.0, body_cog_height_m: 1.70}
  - {name: "5", length_m: 24.775, body_mass_kg: 41200.0, body_pitch_inertia_kg_m2: 1687552.0, body_roll_inertia_kg_m2: 72900.0, body_yaw_inertia_kg_m2: 1687552.0, body_cog_height_m: 1.70}
  - {name: "6", length_m: 24.775, body_mass_kg: 47800.0, body_pitch_inertia_kg_m2: 1957888.0, body_roll_inertia_kg_m2: 84600.0, body_yaw_inertia_kg_m2: 1957888.0, body_cog_height_m: 1.70}
  - {name: "7", length_m: 24.775, body_mass_kg: 47800.0, body_pitch_inertia_kg_m2: 1957888.0, body_roll_inertia_kg_m2: 84600.0, body_yaw_inertia_kg_m2: 1957888.0, body_cog_height_m: 1.70}
  - {name: "8 end car", length_m: 25.835, body_mass_kg: 47800.0, body_pitch_inertia_kg_m2: 1957888.0, body_roll_inertia_kg_m2: 84600.0, body_yaw_inertia_kg_m2: 1957888.0, body_cog_height_m: 1.70}
