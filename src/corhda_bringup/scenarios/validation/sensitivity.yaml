# Sensitivity of the results to the plant parameters the thesis does not give (one at a time,
# all others at the thesis_like values): how FC/PC id2 and the minimum true tension move.
section: sensitivity
ee: ee2
profile: thesis_like
tests: ["12", "14"]           # path 1 at 2.4 m/s / 19 m/s^2 and at 5.6 m/s / 104 m/s^2
cycles: 1
controllers: [hce, ikc]
parameters:
  - {name: "cable EA [N]", kind: cable_stiffness, model: 1.0e+5, base: 8.0e+4, values: [5.0e+4, 8.0e+4, 1.0e+5, 1.5e+5]}
  - {name: "pulley radius [mm]", kind: pulley_radius, model: 20.0, base: 21.0, values: [19.0, 20.0, 21.0, 23.0]}
  - {name: "EE inertia (x model)", kind: ee_inertia_scale, model: 1.0, base: 1.0, values: [0.5, 1.0, 2.0]}
  - {name: "friction scale (x Eq. 3.3)", kind: friction_scale, model: 1.0, base: 1.15, values: [0.85, 1.0, 1.15, 1.3]}
  - {name: "stiction [N m]", kind: stiction, model: 0.0, base: 0.02, values: [0.0, 0.02, 0.05]}
  - {name: "drum inertia J_D [kg mm^2]", kind: drum_inertia, model: 195.3, base: 205.0, values: [195.3, 205.0, 225.0]}
quick:
  tests: ["12"]
  parameters: [cable_stiffness, friction_scale]
  values: 2
