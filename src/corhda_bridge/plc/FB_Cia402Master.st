(* CiA 402, the master's side for one drive: the same rules as corhda_bridge.cia402.Cia402Master
   (docs/bridge.md). Enable sequence Switch on disabled -> Ready to switch on -> Switched on ->
   Operation enabled; a drive not wanted enabled is kept in Switched on (torque off, brake closed);
   a fault is reset (bit 7 for one cycle, after a cycle without) only on a rising edge of the enable
   request; the drive's own Quick stop active is taken to Switch on disabled, never re-enabled.

   Python mirror (test_plc_source.py; corhda_bridge.plc_source.MIRRORS):
     F_Cia402State     corhda_bridge.cia402.decode_state
     FB_Cia402Master   corhda_bridge.cia402.Cia402Master.controlword *)
TYPE E_Cia402State :
(
    NotReadyToSwitchOn := 0,
    SwitchOnDisabled := 1,
    ReadyToSwitchOn := 2,
    SwitchedOn := 3,
    OperationEnabled := 4,
    QuickStopActive := 5,
    FaultReactionActive := 6,
    Fault := 7,
    Unknown := 99
) UDINT;
END_TYPE

FUNCTION F_Cia402State : E_Cia402State
VAR_INPUT
    nStatusword : UINT;     (* 0x6041 *)
END_VAR
IF (nStatusword AND 16#4F) = 16#00 THEN
    F_Cia402State := E_Cia402State.NotReadyToSwitchOn;
ELSIF (nStatusword AND 16#4F) = 16#40 THEN
    F_Cia402State := E_Cia402State.SwitchOnDisabled;
ELSIF (nStatusword AND 16#6F) = 16#21 THEN
    F_Cia402State := E_Cia402State.ReadyToSwitchOn;
ELSIF (nStatusword AND 16#6F) = 16#23 THEN
    F_Cia402State := E_Cia402State.SwitchedOn;
ELSIF (nStatusword AND 16#6F) = 16#27 THEN
    F_Cia402State := E_Cia402State.OperationEnabled;
ELSIF (nStatusword AND 16#6F) = 16#07 THEN
    F_Cia402State := E_Cia402State.QuickStopActive;
ELSIF (nStatusword AND 16#4F) = 16#0F THEN
    F_Cia402State := E_Cia402State.FaultReactionActive;
ELSIF (nStatusword AND 16#4F) = 16#08 THEN
    F_Cia402State := E_Cia402State.Fault;
ELSE
    F_Cia402State := E_Cia402State.Unknown;
END_IF
END_FUNCTION

FUNCTION_BLOCK FB_Cia402Master
VAR_INPUT
    nStatusword : UINT;     (* 0x6041 of this cycle *)
    bEnable : BOOL;         (* the set-point stream wants the axis in Operation enabled *)
END_VAR
VAR_OUTPUT
    nControlword : UINT;    (* 0x6040 for this cycle *)
    eState : E_Cia402State;
END_VAR
VAR
    bWantBefore : BOOL;
    bResetPending : BOOL;
    nLastControlword : UINT;
END_VAR
eState := F_Cia402State(nStatusword := nStatusword);
IF bEnable AND NOT bWantBefore
        AND (eState = E_Cia402State.Fault OR eState = E_Cia402State.FaultReactionActive) THEN
    bResetPending := TRUE;
END_IF
bWantBefore := bEnable;
CASE eState OF
    E_Cia402State.Fault:
        IF bResetPending AND (nLastControlword AND 16#80) = 0 THEN
            nControlword := 16#80;                  (* fault reset: the rising edge of bit 7 *)
            bResetPending := FALSE;
        ELSE
            nControlword := 16#00;                  (* disable voltage *)
        END_IF
    E_Cia402State.SwitchOnDisabled:
        nControlword := 16#06;                      (* shutdown *)
    E_Cia402State.ReadyToSwitchOn:
        nControlword := 16#07;                      (* switch on *)
    E_Cia402State.SwitchedOn, E_Cia402State.OperationEnabled:
        IF bEnable THEN
            nControlword := 16#0F;                  (* enable operation *)
        ELSE
            nControlword := 16#07;                  (* disable operation *)
        END_IF
ELSE
    nControlword := 16#00;      (* not ready, fault reaction, the drive's own quick stop, unknown *)
END_CASE
nLastControlword := nControlword;
END_FUNCTION_BLOCK
