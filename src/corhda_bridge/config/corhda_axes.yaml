# CORHDA's eight winch drives behind the PLC (corhda_bridge.cia402.load_axis_mapping): one entry per
# cable, Table 4.1 order. axis: the PLC axis (AX8000 channel, 1-based) winding that cable;
# direction: +1 when the drive's positive direction pays the cable out; encoder_reference_counts:
# the contract's count (corhda_drive.drive_io) at which the drive reports 0 (0x6064);
# rated_torque_nm: the motor's rated torque (0x6076, 1000 per mille of 0x6077 / 0x60B2).
# Sign conventions and the commissioning check at standstill: docs/bridge.md.
robot: corhda
fe_sign: 1          # 0x60F4 = position actual - position demand (AX8000 manual); -1 flips it
brake: true         # holding brakes close whenever the power stage is off
axes:
  - {cable: 1, axis: 1, direction: 1, encoder_reference_counts: 0, rated_torque_nm: 2.1}
  - {cable: 2, axis: 2, direction: 1, encoder_reference_counts: 0, rated_torque_nm: 2.1}
  - {cable: 3, axis: 3, direction: 1, encoder_reference_counts: 0, rated_torque_nm: 2.1}
  - {cable: 4, axis: 4, direction: 1, encoder_reference_counts: 0, rated_torque_nm: 2.1}
  - {cable: 5, axis: 5, direction: 1, encoder_reference_counts: 0, rated_torque_nm: 2.1}
  - {cable: 6, axis: 6, direction: 1, encoder_reference_counts: 0, rated_torque_nm: 2.1}
  - {cable: 7, axis: 7, direction: 1, encoder_reference_counts: 0, rated_torque_nm: 2.1}
  - {cable: 8, axis: 8, direction: 1, encoder_reference_counts: 0, rated_torque_nm: 2.1}
assumptions:
  axes: "the cell's wiring is not in the thesis: axis i winds cable i, every motor paying out in its positive sense, absolute encoders referenced so that the contract's counts are the drive's (the plant profiles' offset_counts 0); to be checked at commissioning (docs/bridge.md)"
  rated_torque_nm: "the motor's nominal torque of Table 4.x (winch.torque_nominal_nm, 2.1 N m, L1026)"
