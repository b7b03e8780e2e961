(* generated from corhda_bridge.plc_layout (LAYOUT_VERSION 2, 8 axes): do not edit, regenerate *)
{attribute 'qualified_only'}
VAR_GLOBAL CONSTANT
    LAYOUT_VERSION : UDINT := 2;
    NUM_AXES : INT := 8;
    RING_SLOTS : UDINT := 64;
    FEEDBACK_SLOTS : UDINT := 64;
    MAX_PATHS : UDINT := 4;
    PATH_MAX_SAMPLES : UDINT := 4000;
    PLC_FAULT_BRIDGE_HEARTBEAT : UDINT := 1;
    PLC_FAULT_RING_OVERRUN : UDINT := 2;
    PLC_FAULT_PATH : UDINT := 3;
END_VAR
{attribute 'qualified_only'}
VAR_GLOBAL
    nLayoutVersion : UDINT := LAYOUT_VERSION; (* 4 bytes *)
    stHeader : ST_PlcHeader; (* 176 bytes *)
    stBridge : ST_BridgeControl; (* 12 bytes *)
    aSetpoint : ARRAY [0..63] OF ST_Setpoint; (* 7680 bytes *)
    aFeedback : ARRAY [0..63] OF ST_Feedback; (* 12096 bytes *)
    aPathHeader : ARRAY [0..3] OF ST_PathHeader; (* 84 bytes *)
    aPathPosition : ARRAY [0..127999] OF DINT; (* 512000 bytes *)
    aPathStatic : ARRAY [0..127999] OF DINT; (* 512000 bytes *)
    aPathVelocity : ARRAY [0..127999] OF DINT; (* 512000 bytes *)
END_VAR
