(* The bridge's PLC program: one cycle per 1 ms task cycle (TwinCAT task "PlcTask", 1 ms, the
   EtherCAT's cycle). docs/bridge.md "The cycle": take the ring slot stamped with the cycle's tick
   into the PLC's own set-point queue (a ring that runs dry is a starved drive side: the queue
   extrapolates along the drive path the bridge uploaded, then stops along it: the controlled stop
   does not depend on the bridge, its host or the network), watch the bridge's heartbeat, drive the
   CiA 402 master of every AX8000 axis, report the feedback of every tick into its ring.

   Python mirror, POU by POU (checked by test_plc_source.py; corhda_bridge.plc_source.MIRRORS):
     MAIN                          corhda_bridge.plc_emulator.PlcEmulator._loop (the 1 ms task)
     FB_PlcProgram                 corhda_bridge.plc_emulator.PlcProgram.cycle
     FB_PlcProgram.M_Start         corhda_bridge.plc_emulator.PlcEmulator.__init__ (queue reset at tick 0, publish(0))
     FB_PlcProgram.M_Fault         corhda_bridge.plc_emulator.PlcProgram._fault
     FB_PlcProgram.M_TakePaths     corhda_bridge.plc_emulator.PlcProgram._take_paths
     FB_PlcProgram.M_Publish       corhda_bridge.plc_emulator.PlcProgram.publish
     F_CommandSource               corhda_drive.setpoint_queue.COMMAND_SOURCE

   The order within a cycle differs from the emulator's by where the cycle starts, not in what it
   does: the emulator takes tick k, steps its plant and publishes the state of tick k + 1 in the
   same call; here the drives' inputs of tick k + 1 arrive with the next task cycle, which first
   judges them (the queue's FE window and status bits on the event of tick k), publishes them, then
   takes tick k + 1. The queue sees the same calls in the same order.

   Not here (the emulator's own): its ADS server, RUN / STOP (TwinCAT stops this task; the AX8000s
   then take their own fault reaction), the fault injection (GVL_Emulator) and the stalled ring. *)
PROGRAM MAIN
VAR
    fbProgram : FB_PlcProgram;
END_VAR
fbProgram();
END_PROGRAM

FUNCTION_BLOCK FB_PlcProgram
VAR
    aAxis : ARRAY [1..8] OF FB_Ax8000Axis;
    fbQueue : FB_SetpointQueue;
    bStarted : BOOL;
    nTick : ULINT;                          (* this cycle's tick *)
    eEvent : E_QueueEvent;                  (* what the queue did in the last cycle *)
    bStreaming : BOOL;                      (* a set-point has come since the bridge's run started *)
    nEpoch : ULINT;
    nHbLast : UDINT;
    nHbAge : UDINT;
    aLoaded : ARRAY [0..3] OF UDINT;        (* the path id taken from each path slot *)
    nReadTick : ULINT;
    stSlot : ST_Setpoint;
    stCmd : ST_QueueCommand;
    bHave : BOOL;
    aFe : ARRAY [1..8] OF DINT;
    aBits : ARRAY [1..8] OF UINT;
    i : INT;
END_VAR
IF NOT bStarted THEN
    M_Start();
ELSE
    (* the state the last cycle's set-points led to: the queue's FE window and bits, then the feedback *)
    FOR i := 1 TO GVL_Bridge.NUM_AXES DO
        aFe[i] := aAxis[i].M_FollowingError();
    END_FOR
    fbQueue.M_StatusBits(eEvent := eEvent, aFollowingError := aFe, nStateTick := nTick, aBits => aBits);
    M_Publish(nAtTick := nTick, aQueueBits := aBits, nSource := F_CommandSource(eEvent := eEvent));
END_IF
(* a new bridge run: its paths are taken again, the PLC's fault cleared *)
IF GVL_Bridge.stBridge.nEpoch <> nEpoch THEN
    nEpoch := GVL_Bridge.stBridge.nEpoch;
    bStreaming := FALSE;
    nHbAge := 0;
    FOR i := 0 TO 3 DO
        aLoaded[i] := 0;
    END_FOR
    GVL_Bridge.stHeader.nFaultCode := 0;
    GVL_Bridge.stHeader.sFault := '';
END_IF
(* the bridge's heartbeat: unchanged for BRIDGE_HEARTBEAT_TIMEOUT_TICKS cycles while it streams *)
IF GVL_Bridge.stBridge.nHeartbeat <> nHbLast THEN
    nHbLast := GVL_Bridge.stBridge.nHeartbeat;
    nHbAge := 0;
ELSIF bStreaming THEN
    nHbAge := nHbAge + 1;
    IF nHbAge = GVL_DriveSide.BRIDGE_HEARTBEAT_TIMEOUT_TICKS THEN
        M_Fault(nCode := GVL_Bridge.PLC_FAULT_BRIDGE_HEARTBEAT,
                sText := CONCAT(CONCAT('bridge heartbeat lost at tick ', ULINT_TO_STRING(nTick)),
                                CONCAT(CONCAT(' (unchanged for ', UDINT_TO_STRING(nHbAge)), ' cycles)')));
    END_IF
END_IF
M_TakePaths();
(* the ring: the slot stamped with this tick, else an underrun (a later tick in it: an overrun) *)
stSlot := GVL_Bridge.aSetpoint[nTick MOD GVL_Bridge.RING_SLOTS];
bHave := stSlot.nTick = nTick;
IF bHave THEN
    FOR i := 1 TO GVL_Bridge.NUM_AXES DO
        stCmd.aPosition[i] := DINT_TO_LINT(stSlot.aTargetPosition[i]);
        stCmd.aVelocity[i] := DINT_TO_LREAL(stSlot.aVelocityOffset[i]);
        stCmd.aEnable[i] := stSlot.aEnable[i];
    END_FOR
    stCmd.nPathId := stSlot.nPathId;
    stCmd.nNextPathId := stSlot.nNextPathId;
    stCmd.fPathSample := stSlot.fPathSample;
    stCmd.fPathRate := stSlot.fPathRate;
    bStreaming := TRUE;
ELSIF bStreaming THEN
    GVL_Bridge.stHeader.nUnderruns := GVL_Bridge.stHeader.nUnderruns + 1;
    IF stSlot.nTick <> GVL_DriveSide.NO_TICK AND stSlot.nTick > nTick THEN
        M_Fault(nCode := GVL_Bridge.PLC_FAULT_RING_OVERRUN,
                sText := CONCAT(CONCAT('ring buffer overrun: slot of tick ', ULINT_TO_STRING(nTick)),
                                CONCAT(' holds tick ', ULINT_TO_STRING(stSlot.nTick))));
    END_IF
END_IF
nReadTick := nTick + 1;
(* the queue, then every axis: its controlword and CSP set-points *)
eEvent := fbQueue.M_Take(nAtTick := nTick, bHave := bHave, stCmd := stCmd);
FOR i := 1 TO GVL_Bridge.NUM_AXES DO
    aAxis[i].M_Command(bEnable := fbQueue.stOut.aEnable[i],
                       nPosition := LINT_TO_DINT(fbQueue.stOut.aPosition[i]),
                       nVelocity := LINT_TO_DINT(F_Rint(fValue := fbQueue.stOut.aVelocity[i])),
                       nTorque := 0);
END_FOR
nTick := nTick + 1;
END_FUNCTION_BLOCK

METHOD M_Start      (* PlcEmulator.__init__: the queue at tick 0 holding the drives' set-points; publish(0) *)
VAR
    stHold : ST_QueueCommand;
    nDemand : DINT;
    aNone : ARRAY [1..8] OF UINT;
    i : INT;
END_VAR
FOR i := 1 TO GVL_Bridge.NUM_AXES DO
    stHold.aEnable[i] := aAxis[i].M_Hold(nDemand => nDemand);
    stHold.aPosition[i] := DINT_TO_LINT(nDemand);
    stHold.aVelocity[i] := 0.0;
    aNone[i] := 0;
END_FOR
stHold.nPathId := 0;
stHold.nNextPathId := 0;
FOR i := 0 TO UDINT_TO_INT(GVL_Bridge.RING_SLOTS) - 1 DO
    GVL_Bridge.aSetpoint[i].nTick := GVL_DriveSide.NO_TICK;     (* no slot written yet *)
    GVL_Bridge.aFeedback[i].nTick := GVL_DriveSide.NO_TICK;
END_FOR
nTick := 0;
nReadTick := 0;
fbQueue.M_Reset(nAtTick := 0, stHold := stHold);
M_Publish(nAtTick := 0, aQueueBits := aNone, nSource := 0);
bStarted := TRUE;
END_METHOD

METHOD M_Fault      (* PlcProgram._fault: the first fault of a run stays, with its text *)
VAR_INPUT
    nCode : UDINT;
    sText : STRING(255);
END_VAR
IF GVL_Bridge.stHeader.nFaultCode = 0 THEN
    GVL_Bridge.stHeader.nFaultCode := nCode;
    GVL_Bridge.stHeader.sFault := sText;            (* STRING(119): the rest is cut *)
END_IF
END_METHOD

METHOD M_TakePaths  (* PlcProgram._take_paths: a path slot with a new id, valid, into the queue *)
VAR
    j : UDINT;
    nId : UDINT;
    nSamples : UDINT;
    fStop : LREAL;
    sWhy : STRING(119);
END_VAR
FOR j := 0 TO GVL_Bridge.MAX_PATHS - 1 DO
    nId := GVL_Bridge.aPathHeader[j].nPathId;
    IF GVL_Bridge.aPathHeader[j].bValid AND nId <> aLoaded[j] THEN
        nSamples := GVL_Bridge.aPathHeader[j].nSamples;
        fStop := GVL_Bridge.aPathHeader[j].fStopTime;
        sWhy := '';
        (* DrivePath.make's checks (the positions are integers by type) *)
        IF nSamples < 1 OR nSamples > GVL_Bridge.PATH_MAX_SAMPLES THEN
            sWhy := CONCAT(CONCAT(UDINT_TO_STRING(nSamples), ' samples (1..'),
                           CONCAT(UDINT_TO_STRING(GVL_Bridge.PATH_MAX_SAMPLES), ')'));
        ELSIF nId = 0 THEN
            sWhy := 'path_id must be > 0, got 0';
        ELSIF NOT (fStop > 0.0 AND fStop <= 1.7976931348623157E308) THEN
            sWhy := CONCAT('stop_time_s must be > 0, got ', LREAL_TO_STRING(fStop));
        ELSIF NOT fbQueue.M_AddPath(nSlot := j) THEN
            sWhy := 'no free path entry';
        END_IF
        IF sWhy = '' THEN
            GVL_Bridge.stHeader.aPathLoaded[j] := nId;
        ELSE
            GVL_Bridge.stHeader.nPathsRefused := GVL_Bridge.stHeader.nPathsRefused + 1;
            M_Fault(nCode := GVL_Bridge.PLC_FAULT_PATH,
                    sText := CONCAT(CONCAT('drive path ', UDINT_TO_STRING(nId)), CONCAT(' refused: ', sWhy)));
        END_IF
        aLoaded[j] := nId;
    END_IF
END_FOR
END_METHOD

METHOD M_Publish    (* PlcProgram.publish: the feedback of a tick into its slot, then the header *)
VAR_INPUT
    nAtTick : ULINT;
    aQueueBits : ARRAY [1..8] OF UINT;
    nSource : USINT;
END_VAR
VAR
    nSlot : ULINT;
    i : INT;
END_VAR
nSlot := nAtTick MOD GVL_Bridge.FEEDBACK_SLOTS;
FOR i := 1 TO GVL_Bridge.NUM_AXES DO
    aAxis[i].M_Feedback(nAxis := i, stFeedback := GVL_Bridge.aFeedback[nSlot]);
    GVL_Bridge.aFeedback[nSlot].aQueueBits[i] := aQueueBits[i];
END_FOR
GVL_Bridge.aFeedback[nSlot].nQueueSource := nSource;
GVL_Bridge.aFeedback[nSlot].nPlcStarved := fbQueue.stCounters.nStarved;
GVL_Bridge.aFeedback[nSlot].nTick := nAtTick;
(* the header last: the bridge reads it first and trusts the slots up to nCycle *)
GVL_Bridge.stHeader.nCycle := nAtTick;
GVL_Bridge.stHeader.nReadTick := nReadTick;
GVL_Bridge.stHeader.nHeartbeat := GVL_Bridge.stHeader.nHeartbeat + 1;      (* UDINT: wraps as the mirror's *)
GVL_Bridge.stHeader.nBridgeHeartbeat := nHbLast;
END_METHOD

FUNCTION F_CommandSource : USINT   (* setpoint_queue.COMMAND_SOURCE: DriveState.command_source of an event *)
VAR_INPUT
    eEvent : E_QueueEvent;
END_VAR
CASE eEvent OF
    E_QueueEvent.Applied:
        F_CommandSource := GVL_DriveSide.COMMAND_APPLIED;
    E_QueueEvent.Extrapolated:
        F_CommandSource := GVL_DriveSide.COMMAND_EXTRAPOLATED;
    E_QueueEvent.Held:
        F_CommandSource := GVL_DriveSide.COMMAND_HELD;
    E_QueueEvent.QuickStop:
        F_CommandSource := GVL_DriveSide.COMMAND_QUICK_STOP;
    E_QueueEvent.Stopping:
        F_CommandSource := GVL_DriveSide.COMMAND_STOPPING;
ELSE
    F_CommandSource := GVL_DriveSide.COMMAND_IDLE;
END_CASE
END_FUNCTION
