(* generated from corhda_bridge.plc_layout (LAYOUT_VERSION 2, 8 axes): do not edit, regenerate *)

{attribute 'pack_mode' := '1'}
TYPE ST_PlcHeader :
    STRUCT
        nCycle : ULINT; (* tick of the newest feedback slot *)
        nReadTick : ULINT; (* next set-point tick the PLC takes *)
        nHeartbeat : UDINT; (* +1 every PLC cycle *)
        nBridgeHeartbeat : UDINT; (* the bridge heartbeat seen last *)
        nUnderruns : UDINT; (* cycles without their set-point while streaming *)
        nLateSlots : UDINT; (* slots for ticks already past *)
        nFaultCode : UDINT; (* PLC_FAULT_* (0: none) *)
        sFault : STRING(119);
        aPathLoaded : ARRAY [0..3] OF UDINT; (* path ids the PLC holds *)
        nPathsRefused : UDINT;
    END_STRUCT
END_TYPE

{attribute 'pack_mode' := '1'}
TYPE ST_Setpoint :
    STRUCT
        nTick : ULINT; (* the tick this slot is for *)
        nPathId : UDINT; (* DrivePath id (0: on no path) *)
        nNextPathId : UDINT; (* the path that follows nPathId at its end (plans back to back; 0: none) *)
        fPathSample : LREAL; (* sample on that path *)
        fPathRate : LREAL; (* path samples per tick *)
        aEnable : ARRAY [1..8] OF BOOL; (* axis wanted enabled *)
        aTargetPosition : ARRAY [1..8] OF DINT; (* 0x607A *)
        aVelocityOffset : ARRAY [1..8] OF DINT; (* 0x60B1 [counts/s] *)
        aTorqueOffset : ARRAY [1..8] OF INT; (* 0x60B2 [per mille] *)
    END_STRUCT
END_TYPE

{attribute 'pack_mode' := '1'}
TYPE ST_Feedback :
    STRUCT
        nTick : ULINT; (* the tick this slot is for *)
        nQueueSource : USINT; (* the PLC queue's DriveState.command_source *)
        nPlcStarved : UDINT; (* the PLC queue's starved ticks *)
        aStatusword : ARRAY [1..8] OF UINT; (* 0x6041 *)
        aErrorCode : ARRAY [1..8] OF UINT; (* 0x603F *)
        aControlword : ARRAY [1..8] OF UINT; (* 0x6040 sent *)
        aQueueBits : ARRAY [1..8] OF UINT; (* DriveState bits 1, 5-7 of the PLC queue *)
        aPositionActual : ARRAY [1..8] OF DINT; (* 0x6064 *)
        aVelocityActual : ARRAY [1..8] OF DINT; (* 0x606C *)
        aTorqueActual : ARRAY [1..8] OF INT; (* 0x6077 [per mille] *)
        aFollowingError : ARRAY [1..8] OF DINT; (* 0x60F4 *)
    END_STRUCT
END_TYPE

{attribute 'pack_mode' := '1'}
TYPE ST_BridgeControl :
    STRUCT
        nHeartbeat : UDINT; (* +1 with every write of the bridge *)
        nEpoch : ULINT; (* the bridge's drive run *)
    END_STRUCT
END_TYPE

{attribute 'pack_mode' := '1'}
TYPE ST_PathHeader :
    STRUCT
        nPathId : UDINT; (* DrivePath id (0: on no path) *)
        nSamples : UDINT; (* N *)
        fStopTime : LREAL; (* stop_time_s *)
        nFadeTicks : UDINT; (* correction_fade_ticks *)
        bValid : BOOL; (* TRUE once the arrays are written *)
    END_STRUCT
END_TYPE
