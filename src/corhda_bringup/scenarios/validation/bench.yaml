# Two-winch test bench of thesis section 5.2 (L1411-1535): two opposite vertical cables, the
# lower one force-controlled by HC-e with a constant K_i = 200 (bench2.yaml), the upper one
# position-controlled. Truth: corhda_eval.closed_loop.TwoWinchBench = two winch chains of the
# plant profile (CORHDA winch, drive, friction, noise, cable EA) coupled by one EE point mass.
section: bench
robot: bench2
profile: thesis_like
y_low_m: 0.8                  # EE height at the bottom of the stroke
stroke_m: 1.0                 # "1 m displacement" (L1419)
durations_s: [0.5, 1.0, 2.0, 4.0]
dwell_s: 0.3                  # at rest before, between and after the two moves
constant_forces_n: [50.0, 150.0]
ramp: {rate_nps: 25.0, low_n: 50.0, high_n: 150.0}                 # Table 5.14
fast_ramps: {duration_s: 0.5, rates_nps: [120.0, 300.0], low_n: 20.0, high_n: 140.0}   # Table 5.15
fast_moves: {ee: dummy, stroke_m: 1.5, y_low_m: 0.55, durations_s: [0.3, 0.2], force_n: 100.0}  # Fig. 5.17
quick:
  durations_s: [1.0]
  constant_forces_n: [50.0]
assumptions:
  law: "the unnamed bench law is the double-S with t_a = 4T/9, t_j = 8T/99 (BENCH_LAW): it reproduces every v_max, a_max of L1479-1484 (control.md 4.2)"
  order: "one plan per case: dwell, Up (against gravity), dwell, Dw, dwell; indices over the Up and the Dw move separately"
  ramp: "the 25 N/s ramp is a triangle wave 50 -> 150 -> 50 N running through the whole plan (moving and at rest, L1492); the fast ramps 20 <-> 140 N at 120 and 300 N/s likewise with T = 0.5 s"
  load_cell: "the thesis corrects its load cell with Eq. 5.6 to get the lower-cable force; the simulation reports that force directly (no cell noise)"
  ee_mass: "bench EE 0.4 kg (bench2.yaml; m_EE is not given, L1440)"
  upper_force: "the upper cable's desired force is f_des + m (g + a) (equilibrium of the 1-D EE), the bench's whole force distribution"
  homing: "the bench starts at rest at y_low with the cables at the desired forces and is homed there with those forces known"
