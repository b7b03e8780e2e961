(* One AX8000 axis (one channel of an AX8xxx drive module) in CSP, the CiA 402 drive profile over
   CoE: its process data linked in the TwinCAT I/O configuration, the master's side of its state
   machine (FB_Cia402Master), the set-points out and the feedback in, in drive units.

   Python mirror (test_plc_source.py; corhda_bridge.plc_source.MIRRORS):
     FB_Ax8000Axis             corhda_bridge.plc_emulator.EmulatedDrives (one axis of it)
     FB_Ax8000Axis.M_Command   corhda_bridge.plc_emulator.EmulatedDrives.cycle (the controlword from
                               the statusword and the wanted enable, the CSP set-points of the cycle)
     FB_Ax8000Axis.M_Feedback  corhda_bridge.plc_emulator.EmulatedDrives.record (what the axis reports)
     FB_Ax8000Axis.M_Hold      corhda_bridge.core.BridgeCore.hold_of (the set-point it follows: actual - FE)
   The emulator's drive itself (cia402.DriveStateMachine, hw_sim's plant) is the AX8000 and the
   cell: it has no ST counterpart. The statusword's bit 11 (internal limit) is the drive's own here;
   the emulator sets it from the plant's torque / speed limit.

   Commissioning (docs/hardware.md): the CoE start-up list sets 0x6060 modes of operation = 8 (CSP),
   the drive's own velocity pre-control off (0x60B1 carries the controller's feed-forward), its
   following-error window 0x6065 / 0x6066 wider than the PLC queue's (GVL_DriveSide.FE_WINDOW_COUNTS)
   and the sign of 0x60F4 (actual - demand, fe_sign in config/corhda_axes.yaml). *)
FUNCTION_BLOCK FB_Ax8000Axis
VAR_OUTPUT
    eState : E_Cia402State;         (* the state the last statusword reported *)
END_VAR
VAR
    (* inputs (TxPDO, drive -> PLC), linked to the axis *)
    nStatusword AT %I* : UINT;              (* 0x6041 *)
    nErrorCode AT %I* : UINT;               (* 0x603F *)
    nPositionActual AT %I* : DINT;          (* 0x6064 [counts] *)
    nVelocityActual AT %I* : DINT;          (* 0x606C [counts/s] *)
    nTorqueActual AT %I* : INT;             (* 0x6077 [per mille of 0x6076] *)
    nFollowingErrorActual AT %I* : DINT;    (* 0x60F4 [counts] *)
    (* outputs (RxPDO, PLC -> drive) *)
    nControlword AT %Q* : UINT;             (* 0x6040 *)
    nTargetPosition AT %Q* : DINT;          (* 0x607A [counts] *)
    nVelocityOffset AT %Q* : DINT;          (* 0x60B1 [counts/s] *)
    nTorqueOffset AT %Q* : INT;             (* 0x60B2 [per mille] *)
    fbMaster : FB_Cia402Master;
END_VAR
END_FUNCTION_BLOCK

METHOD M_Command    (* EmulatedDrives.cycle, per axis: the controlword and the set-points of this cycle *)
VAR_INPUT
    bEnable : BOOL;                 (* the queue's output wants the axis in Operation enabled *)
    nPosition : DINT;               (* 0x607A *)
    nVelocity : DINT;               (* 0x60B1 *)
    nTorque : INT;                  (* 0x60B2 *)
END_VAR
fbMaster(nStatusword := nStatusword, bEnable := bEnable);
eState := fbMaster.eState;
nControlword := fbMaster.nControlword;
nTargetPosition := nPosition;
nVelocityOffset := nVelocity;
nTorqueOffset := nTorque;
END_METHOD

METHOD M_Feedback   (* EmulatedDrives.record, per axis: what the axis reports, into a feedback slot *)
VAR_INPUT
    nAxis : INT;                    (* 1..NUM_AXES *)
END_VAR
VAR_IN_OUT
    stFeedback : ST_Feedback;
END_VAR
stFeedback.aStatusword[nAxis] := nStatusword;
stFeedback.aErrorCode[nAxis] := nErrorCode;
stFeedback.aControlword[nAxis] := nControlword;        (* the one sent last cycle *)
stFeedback.aPositionActual[nAxis] := nPositionActual;
stFeedback.aVelocityActual[nAxis] := nVelocityActual;
stFeedback.aTorqueActual[nAxis] := nTorqueActual;
stFeedback.aFollowingError[nAxis] := nFollowingErrorActual;
END_METHOD

METHOD M_Hold : BOOL   (* the drive's set-point now (actual - FE) and whether it is enabled: the queue's hold at start *)
VAR_OUTPUT
    nDemand : DINT;
END_VAR
nDemand := nPositionActual - nFollowingErrorActual;
M_Hold := F_Cia402State(nStatusword := nStatusword) = E_Cia402State.OperationEnabled;
END_METHOD

METHOD M_FollowingError : DINT     (* 0x60F4 of the state the last cycle ended in *)
M_FollowingError := nFollowingErrorActual;
END_METHOD
