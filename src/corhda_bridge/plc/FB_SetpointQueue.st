(* The PLC's own drive-side set-point queue, in drive units and PLC axis order: the rules of
   corhda_drive.setpoint_queue.SetpointQueue, which the emulator's Python mirror runs
   (corhda_bridge.plc_emulator.PlcEmulator.queue, docs/bridge.md "The cycle").

   Python mirror, POU by POU (checked by test_plc_source.py; corhda_bridge.plc_source.MIRRORS):
     FB_SetpointQueue               SetpointQueue (its state; in drive units, axis order)
     F_Rint                         numpy.rint (round half to even)
     F_AnyEnabled                   numpy.any (of the enables)
     FB_SetpointQueue.M_Reset       SetpointQueue.reset
     FB_SetpointQueue.M_AddPath     SetpointQueue.add_path (the drive paths, the newest MAX_PATHS by id)
     FB_SetpointQueue.M_Take        SetpointQueue.take (push of the ring's slot of this tick + take)
     FB_SetpointQueue.M_Implausible SetpointQueue._implausible (plausibility: speed, acceleration, far start)
     FB_SetpointQueue.M_Apply       SetpointQueue._apply
     FB_SetpointQueue.M_NewBranch   SetpointQueue._new_branch (+ _Branch.__init__, with its next_path)
     FB_SetpointQueue.M_Advance     _Branch.advance (the extrapolation and the stop along the drive path;
                                    past its last sample at rate 1, on along the next path: back to back;
                                    a sample < 0, a plan announced: braking there stays at rest)
     FB_SetpointQueue.M_Setpoint    DrivePath.setpoint / DrivePath.velocity (+ DrivePath._where: the
                                    sample clamped to [0, N-1], so an announced plan is at its sample 0)
     FB_SetpointQueue.M_Starve      SetpointQueue._starve (extrapolation, the stop, hold, brakes)
     FB_SetpointQueue.M_Out         SetpointQueue._out
     FB_SetpointQueue.M_StatusBits  SetpointQueue.with_status (+ _check_fe_window: the FE window)

   What the PLC's queue leaves out: push()'s rules for late, duplicate, conflicting and too early
   commands. The ring is the queue's store here: the PLC takes the slot stamped with its own tick
   in the same cycle (PlcProgram.cycle: push(k) then take(k)), so none of them can occur.
   The limits (GVL_DriveSide) are generated from drive_limits(robot, period) of the nominal robot. *)

TYPE E_QueueEvent :
(
    Idle := 0,              (* setpoint_queue.IDLE: nothing enabled, drives as they are *)
    Applied := 1,           (* APPLIED: the set-point stamped for this tick *)
    Extrapolated := 2,      (* EXTRAPOLATED: starved, the motion continued *)
    Held := 3,              (* HELD: starved, at rest with torque on *)
    QuickStop := 4,         (* QUICK_STOP: brakes closed, torque off *)
    Stopping := 5           (* STOPPING: braking along the drive path *)
) USINT;
END_TYPE

TYPE ST_QueueCommand :     (* corhda_drive.drive_io.DriveCommand in drive units, axis order *)
    STRUCT
        aPosition : ARRAY [1..8] OF LINT;       (* 0x607A [counts] *)
        aVelocity : ARRAY [1..8] OF LREAL;      (* 0x60B1 [counts/s] *)
        aEnable : ARRAY [1..8] OF BOOL;
        nPathId : UDINT;                        (* 0: on no drive path *)
        nNextPathId : UDINT;                    (* the path that follows nPathId at its end (0: none) *)
        fPathSample : LREAL;
        fPathRate : LREAL;
    END_STRUCT
END_TYPE

TYPE ST_QueueCounters :    (* setpoint_queue.QueueCounters (the push counters cannot occur here) *)
    STRUCT
        nApplied : UDINT;
        nStarved : UDINT;
        nExtrapolated : UDINT;
        nHeld : UDINT;
        nQuickStopTicks : UDINT;
        nQuickStops : UDINT;
        nIgnoredInStop : UDINT;
        nPathStops : UDINT;
        nAxisStops : UDINT;
        nStopping : UDINT;
        nRefused : UDINT;
        nFeWindowFaults : UDINT;
    END_STRUCT
END_TYPE

FUNCTION F_Rint : LINT     (* numpy.rint: to the nearest integer, halves to the even one *)
VAR_INPUT
    fValue : LREAL;
END_VAR
VAR
    nNear : LINT;
    fRest : LREAL;
END_VAR
nNear := LREAL_TO_LINT(fValue);            (* whatever the conversion's own rounding: corrected below *)
fRest := fValue - LINT_TO_LREAL(nNear);    (* exact for |fValue| < 2^52 *)
IF fRest > 0.5 THEN
    nNear := nNear + 1;
ELSIF fRest < -0.5 THEN
    nNear := nNear - 1;
ELSIF fRest = 0.5 AND (nNear MOD 2) <> 0 THEN
    nNear := nNear + 1;
ELSIF fRest = -0.5 AND (nNear MOD 2) <> 0 THEN
    nNear := nNear - 1;
END_IF
F_Rint := nNear;
END_FUNCTION

FUNCTION_BLOCK FB_SetpointQueue
VAR_INPUT
    fPeriod : LREAL := GVL_DriveSide.PERIOD_S;
    nExtrapolateTicks : UDINT := GVL_DriveSide.EXTRAPOLATE_TICKS;
    nHoldTicks : UDINT := GVL_DriveSide.HOLD_TICKS;
    fMaxStep : LREAL := GVL_DriveSide.MAX_STEP_COUNTS;                (* <= 0: unchecked (None) *)
    fMaxStepChange : LREAL := GVL_DriveSide.MAX_STEP_CHANGE_COUNTS;
    fMaxStartStep : LREAL := GVL_DriveSide.MAX_START_STEP_COUNTS;
    fFeWindow : LREAL := GVL_DriveSide.FE_WINDOW_COUNTS;
    nFeWindowTicks : UDINT := GVL_DriveSide.FE_WINDOW_TICKS;
END_VAR
VAR_OUTPUT
    stOut : ST_QueueCommand;        (* what the drives follow this cycle *)
    eLastEvent : E_QueueEvent;
    bStopped : BOOL;                (* in_quick_stop: latched until acknowledged at rest *)
    sFault : STRING(119);           (* the refusal / FE-window fault that latched the stop ('' none) *)
    stCounters : ST_QueueCounters;
END_VAR
VAR
    nTick : ULINT;                  (* the next tick to take *)
    stLast : ST_QueueCommand;       (* _last *)
    nLastTick : LINT;
    bLastIsApplied : BOOL;          (* _applied is not None and _applied[1] is _last *)
    nStarvedRun : UDINT;
    nStopRun : UDINT;
    bStarted : BOOL;
    bStopNow : BOOL;
    aOutPos : ARRAY [1..8] OF LINT;         (* the drive's set-point (_out_pos) *)
    aOutStep : ARRAY [1..8] OF LREAL;       (* its last step (_out_step) *)
    aFeRun : ARRAY [1..8] OF UDINT;
    aFeFaulted : ARRAY [1..8] OF BOOL;
    (* the drive paths: MAX_PATHS kept (bKept, the newest by nOrder) + two more the running branch may
       still use after they left them, the path it runs on and the one it carries on along (the Python
       branch holds its own references to both) *)
    aPathId : ARRAY [0..5] OF UDINT;
    aPathSamples : ARRAY [0..5] OF UDINT;
    aPathStopTime : ARRAY [0..5] OF LREAL;
    aPathFade : ARRAY [0..5] OF UDINT;
    aPathKept : ARRAY [0..5] OF BOOL;
    aPathOrder : ARRAY [0..5] OF ULINT;
    nPathOrder : ULINT;
    aPathPos : ARRAY [0..5, 0..3999, 1..8] OF DINT;
    aPathStatic : ARRAY [0..5, 0..3999, 1..8] OF DINT;
    aPathVel : ARRAY [0..5, 0..3999, 1..8] OF DINT;
    (* the branch (_Branch): the drive side's own continuation along a drive path *)
    bBranch : BOOL;
    nBrPath : INT;                          (* index into the path store *)
    nBrNext : INT;                          (* the path it carries on along past nBrPath's end (-1: none) *)
    fBrSample : LREAL;
    fBrRate : LREAL;
    aBrDelta : ARRAY [1..8] OF LREAL;       (* the last command's closed-loop part: fades out *)
    aBrEnable : ARRAY [1..8] OF BOOL;
    bBrAtRest : BOOL;
    nBrTicks : UDINT;
    aSetpointAt : ARRAY [1..8] OF LREAL;    (* M_Setpoint's result *)
    aVelocityAt : ARRAY [1..8] OF LREAL;
END_VAR
END_FUNCTION_BLOCK

METHOD M_Reset     (* SetpointQueue.reset: start (or restart) at nAtTick; stHold is what the drives do *)
VAR_INPUT
    nAtTick : ULINT;
    stHold : ST_QueueCommand;
END_VAR
VAR
    i : INT;
    j : INT;
END_VAR
stLast := stHold;
nLastTick := ULINT_TO_LINT(nAtTick) - 1;
bLastIsApplied := FALSE;
nStarvedRun := 0;
bStopped := FALSE;
nStopRun := 0;
bStarted := FALSE;
bBranch := FALSE;
FOR i := 1 TO GVL_Bridge.NUM_AXES DO
    aOutPos[i] := stHold.aPosition[i];
    aOutStep[i] := 0.0;
    aFeRun[i] := 0;
    aFeFaulted[i] := FALSE;
END_FOR
bStopNow := FALSE;
nBrNext := -1;
FOR j := 0 TO 5 DO
    aPathKept[j] := FALSE;
    aPathId[j] := 0;
END_FOR
sFault := '';
nTick := nAtTick;
eLastEvent := E_QueueEvent.Idle;
stCounters.nApplied := 0;
stCounters.nStarved := 0;
stCounters.nExtrapolated := 0;
stCounters.nHeld := 0;
stCounters.nQuickStopTicks := 0;
stCounters.nQuickStops := 0;
stCounters.nIgnoredInStop := 0;
stCounters.nPathStops := 0;
stCounters.nAxisStops := 0;
stCounters.nStopping := 0;
stCounters.nRefused := 0;
stCounters.nFeWindowFaults := 0;
END_METHOD

METHOD M_AddPath : BOOL    (* SetpointQueue.add_path: keep drive path slot nSlot of GVL_Bridge *)
VAR_INPUT
    nSlot : UDINT;          (* 0..MAX_PATHS-1: aPathHeader[nSlot] and its rows of the path arrays *)
END_VAR
VAR
    j : INT;
    nFree : INT;
    nOldest : INT;
    nKept : INT;
    nFirst : UDINT;
    nBytes : UDINT;
END_VAR
(* the same id again: it leaves the kept ones (pop) and comes in as the newest *)
FOR j := 0 TO 5 DO
    IF aPathKept[j] AND aPathId[j] = GVL_Bridge.aPathHeader[nSlot].nPathId THEN
        aPathKept[j] := FALSE;
    END_IF
END_FOR
(* more than MAX_PATHS: the oldest leaves (evicted before the new one comes in: the same set) *)
nKept := 0;
nOldest := -1;
FOR j := 0 TO 5 DO
    IF aPathKept[j] THEN
        nKept := nKept + 1;
        IF nOldest < 0 THEN
            nOldest := j;
        ELSIF aPathOrder[j] < aPathOrder[nOldest] THEN
            nOldest := j;
        END_IF
    END_IF
END_FOR
IF nKept >= UDINT_TO_INT(GVL_Bridge.MAX_PATHS) THEN
    aPathKept[nOldest] := FALSE;
END_IF
(* a free entry: neither kept nor one the branch uses (there is always one of six: at most three kept
   here, two the branch's) *)
nFree := -1;
FOR j := 0 TO 5 DO
    IF nFree < 0 AND NOT aPathKept[j] AND NOT (bBranch AND (nBrPath = j OR nBrNext = j)) THEN
        nFree := j;
    END_IF
END_FOR
IF nFree < 0 THEN
    M_AddPath := FALSE;
    RETURN;
END_IF
aPathId[nFree] := GVL_Bridge.aPathHeader[nSlot].nPathId;
aPathSamples[nFree] := GVL_Bridge.aPathHeader[nSlot].nSamples;
aPathStopTime[nFree] := GVL_Bridge.aPathHeader[nSlot].fStopTime;
aPathFade[nFree] := GVL_Bridge.aPathHeader[nSlot].nFadeTicks;
nFirst := nSlot * GVL_Bridge.PATH_MAX_SAMPLES * INT_TO_UDINT(GVL_Bridge.NUM_AXES);
nBytes := aPathSamples[nFree] * INT_TO_UDINT(GVL_Bridge.NUM_AXES) * SIZEOF(aPathPos[0, 0, 1]);
(* a copy: the bridge overwrites the slot with a later path while this one may still be braked along *)
MEMCPY(destAddr := ADR(aPathPos[nFree, 0, 1]), srcAddr := ADR(GVL_Bridge.aPathPosition[nFirst]), n := nBytes);
MEMCPY(destAddr := ADR(aPathStatic[nFree, 0, 1]), srcAddr := ADR(GVL_Bridge.aPathStatic[nFirst]), n := nBytes);
MEMCPY(destAddr := ADR(aPathVel[nFree, 0, 1]), srcAddr := ADR(GVL_Bridge.aPathVelocity[nFirst]), n := nBytes);
nPathOrder := nPathOrder + 1;
aPathOrder[nFree] := nPathOrder;
aPathKept[nFree] := TRUE;
M_AddPath := TRUE;
END_METHOD

METHOD M_Setpoint  (* DrivePath.setpoint and DrivePath.velocity at (fSample, fRate) into aSetpointAt / aVelocityAt *)
VAR_INPUT
    nPath : INT;
    fSample : LREAL;
    fRate : LREAL;
END_VAR
VAR
    i : INT;
    fS : LREAL;
    fW : LREAL;
    n0 : INT;
    n1 : INT;
    nLast : INT;
    fRow0 : LREAL;
    fRow1 : LREAL;
END_VAR
(* DrivePath._where *)
nLast := UDINT_TO_INT(aPathSamples[nPath]) - 1;
fS := MIN(MAX(fSample, 0.0), INT_TO_LREAL(nLast));
n0 := DINT_TO_INT(TRUNC(fS));
n1 := MIN(n0 + 1, nLast);
fW := fS - INT_TO_LREAL(n0);
FOR i := 1 TO GVL_Bridge.NUM_AXES DO
    (* the static set-point plus fRate times the dynamic part, the same operations in the same order *)
    fRow0 := DINT_TO_LREAL(aPathStatic[nPath, n0, i])
             + fRate * LINT_TO_LREAL(DINT_TO_LINT(aPathPos[nPath, n0, i]) - DINT_TO_LINT(aPathStatic[nPath, n0, i]));
    fRow1 := DINT_TO_LREAL(aPathStatic[nPath, n1, i])
             + fRate * LINT_TO_LREAL(DINT_TO_LINT(aPathPos[nPath, n1, i]) - DINT_TO_LINT(aPathStatic[nPath, n1, i]));
    aSetpointAt[i] := (1.0 - fW) * fRow0 + fW * fRow1;
    aVelocityAt[i] := fRate * ((1.0 - fW) * DINT_TO_LREAL(aPathVel[nPath, n0, i])
                               + fW * DINT_TO_LREAL(aPathVel[nPath, n1, i]));
END_FOR
END_METHOD

METHOD M_NewBranch : BOOL  (* SetpointQueue._new_branch + _Branch.__init__ from the last applied command *)
VAR
    i : INT;
    j : INT;
END_VAR
M_NewBranch := FALSE;
bBranch := FALSE;
nBrNext := -1;
IF NOT bLastIsApplied OR stLast.nPathId = 0 THEN
    RETURN;
END_IF
IF NOT F_AnyEnabled(aEnable := stLast.aEnable) THEN
    RETURN;
END_IF
(* the path the last command names next (plans back to back), if the drive has it *)
IF stLast.nNextPathId <> 0 THEN
    FOR j := 0 TO 5 DO
        IF aPathKept[j] AND aPathId[j] = stLast.nNextPathId THEN
            nBrNext := j;
        END_IF
    END_FOR
END_IF
FOR j := 0 TO 5 DO
    IF aPathKept[j] AND aPathId[j] = stLast.nPathId THEN
        nBrPath := j;
        fBrSample := stLast.fPathSample;
        fBrRate := stLast.fPathRate;
        M_Setpoint(nPath := j, fSample := fBrSample, fRate := fBrRate);
        FOR i := 1 TO GVL_Bridge.NUM_AXES DO
            aBrDelta[i] := LINT_TO_LREAL(stLast.aPosition[i]) - aSetpointAt[i];
            aBrEnable[i] := stLast.aEnable[i];
        END_FOR
        bBrAtRest := FALSE;
        nBrTicks := 0;
        bBranch := TRUE;
        M_NewBranch := TRUE;
        RETURN;
    END_IF
END_FOR
nBrNext := -1;
END_METHOD

METHOD M_Advance   (* _Branch.advance: one tick along the path; braking: the rate falls to 0 in the stop time;
                      extrapolating past its last sample at rate 1: on along the next path, from its sample 0;
                      at a sample < 0 (a plan from rest, announced): counting up to it, braking: at rest at once *)
VAR_INPUT
    bBraking : BOOL;
END_VAR
VAR
    i : INT;
    fLastSample : LREAL;
    fKeep : LREAL;
END_VAR
fLastSample := UDINT_TO_LREAL(aPathSamples[nBrPath]) - 1.0;
IF bBraking AND fBrSample < 0.0 THEN
    (* the plan was announced, not started (a sample < 0): the EE is at rest at its sample 0 and stays
       there; the sample and the rate as they are (M_Setpoint clamps the sample to 0) *)
    bBrAtRest := TRUE;
ELSE
    IF bBraking THEN            (* the executor's stop law: rate first, then the sample moves by it *)
        fBrRate := MAX(fBrRate - fPeriod / aPathStopTime[nBrPath], 0.0);
    END_IF
    IF NOT bBraking AND nBrNext >= 0 AND fBrRate >= 1.0 AND fBrSample + fBrRate > fLastSample THEN
        (* the controller's next plan starts where this one ends (its sample 0): carry on along it, as
           the controller does; a stop brakes along it from there *)
        nBrPath := nBrNext;
        nBrNext := -1;
        fBrSample := fBrSample - fLastSample;
        fLastSample := UDINT_TO_LREAL(aPathSamples[nBrPath]) - 1.0;
    END_IF
    (* from a sample < 0 (announced) the extrapolation counts up to the plan's start, as the controller does *)
    fBrSample := MIN(fBrSample + fBrRate, fLastSample);
    IF bBraking AND (fBrRate <= 0.0 OR fBrSample >= fLastSample) THEN
        bBrAtRest := TRUE;
        fBrRate := 0.0;
    END_IF
END_IF
nBrTicks := nBrTicks + 1;
IF aPathFade[nBrPath] > 0 THEN
    fKeep := MAX(1.0 - UDINT_TO_LREAL(nBrTicks) / UDINT_TO_LREAL(aPathFade[nBrPath]), 0.0);
ELSE
    fKeep := 1.0;
END_IF
M_Setpoint(nPath := nBrPath, fSample := fBrSample, fRate := fBrRate);
FOR i := 1 TO GVL_Bridge.NUM_AXES DO
    stOut.aPosition[i] := F_Rint(fValue := aSetpointAt[i] + fKeep * aBrDelta[i]);
    stOut.aVelocity[i] := aVelocityAt[i];
    stOut.aEnable[i] := aBrEnable[i];
END_FOR
stOut.nPathId := 0;
stOut.nNextPathId := 0;
END_METHOD

METHOD M_Apply : E_QueueEvent      (* SetpointQueue._apply *)
VAR_INPUT
    nAtTick : ULINT;
    stCmd : ST_QueueCommand;
END_VAR
stLast := stCmd;
nLastTick := ULINT_TO_LINT(nAtTick);
bLastIsApplied := TRUE;
nStarvedRun := 0;
bBranch := FALSE;
bStarted := TRUE;
stCounters.nApplied := stCounters.nApplied + 1;
eLastEvent := E_QueueEvent.Applied;
stOut := stCmd;
M_Apply := E_QueueEvent.Applied;
END_METHOD

METHOD M_Implausible : BOOL        (* SetpointQueue._implausible: TRUE (and sFault says why) if refused *)
VAR_INPUT
    nAtTick : ULINT;
    stCmd : ST_QueueCommand;
END_VAR
VAR
    i : INT;
    aStep : ARRAY [1..8] OF LREAL;
    fDStep : LREAL;
    fLimit : LREAL;
    nWorst : INT;
    bMoving : BOOL;
END_VAR
M_Implausible := FALSE;
IF NOT F_AnyEnabled(aEnable := stCmd.aEnable) THEN
    RETURN;
END_IF
nWorst := 1;
FOR i := 1 TO GVL_Bridge.NUM_AXES DO
    aStep[i] := LINT_TO_LREAL(stCmd.aPosition[i]) - LINT_TO_LREAL(aOutPos[i]);
    IF ABS(aStep[i]) > ABS(aStep[nWorst]) THEN      (* numpy.argmax: the first of the largest *)
        nWorst := i;
    END_IF
END_FOR
IF fMaxStep > 0.0 AND ABS(aStep[nWorst]) > fMaxStep THEN
    sFault := CONCAT(CONCAT('set-point for tick ', ULINT_TO_STRING(nAtTick)),
                     CONCAT(CONCAT(' refused: axis ', INT_TO_STRING(nWorst)),
                            ' steps beyond the axis speed in one cycle'));
    M_Implausible := TRUE;
    RETURN;
END_IF
bMoving := F_AnyEnabled(aEnable := stLast.aEnable) AND bStarted;
IF bMoving THEN
    fLimit := fMaxStepChange;
ELSE
    fLimit := fMaxStartStep;
END_IF
IF fLimit > 0.0 THEN
    nWorst := 1;
    fDStep := 0.0;
    FOR i := 1 TO GVL_Bridge.NUM_AXES DO
        IF bMoving THEN
            aStep[i] := aStep[i] - aOutStep[i];
        END_IF
        IF ABS(aStep[i]) > ABS(aStep[nWorst]) THEN
            nWorst := i;
        END_IF
    END_FOR
    fDStep := aStep[nWorst];
    IF ABS(fDStep) > fLimit THEN
        IF bMoving THEN
            sFault := CONCAT(CONCAT('set-point for tick ', ULINT_TO_STRING(nAtTick)),
                             CONCAT(CONCAT(' refused: axis ', INT_TO_STRING(nWorst)),
                                    ' step change beyond the axis acceleration and torque'));
        ELSE
            sFault := CONCAT(CONCAT('set-point for tick ', ULINT_TO_STRING(nAtTick)),
                             CONCAT(CONCAT(' refused: axis ', INT_TO_STRING(nWorst)),
                                    ' starts far from the drive set-point'));
        END_IF
        M_Implausible := TRUE;
    END_IF
END_IF
END_METHOD

METHOD M_Out : E_QueueEvent        (* SetpointQueue._out: track the set-point the drive follows *)
VAR_INPUT
    eEvent : E_QueueEvent;
END_VAR
VAR
    i : INT;
    bAny : BOOL;
END_VAR
bAny := F_AnyEnabled(aEnable := stOut.aEnable);
FOR i := 1 TO GVL_Bridge.NUM_AXES DO
    IF bAny THEN
        aOutStep[i] := LINT_TO_LREAL(stOut.aPosition[i] - aOutPos[i]);
    ELSE
        aOutStep[i] := 0.0;
    END_IF
    aOutPos[i] := stOut.aPosition[i];
END_FOR
M_Out := eEvent;
END_METHOD

METHOD M_Starve : E_QueueEvent     (* SetpointQueue._starve: no set-point to follow this tick *)
VAR_INPUT
    nAtTick : ULINT;
END_VAR
VAR
    i : INT;
    nSteps : LINT;
    bAny : BOOL;
END_VAR
stCounters.nStarved := stCounters.nStarved + 1;
nStarvedRun := nStarvedRun + 1;
IF nStarvedRun = 1 AND NOT bStopped THEN
    M_NewBranch();
END_IF
(* 1. extrapolation: along the path, or with the last velocity feed-forward *)
IF nStarvedRun <= nExtrapolateTicks AND NOT bStopped AND NOT bStopNow THEN
    stCounters.nExtrapolated := stCounters.nExtrapolated + 1;
    eLastEvent := E_QueueEvent.Extrapolated;
    IF bBranch THEN
        M_Advance(bBraking := FALSE);
    ELSE
        nSteps := ULINT_TO_LINT(nAtTick) - nLastTick;
        FOR i := 1 TO GVL_Bridge.NUM_AXES DO
            stOut.aPosition[i] := stLast.aPosition[i]
                                  + F_Rint(fValue := stLast.aVelocity[i] * fPeriod * LINT_TO_LREAL(nSteps));
            stOut.aVelocity[i] := stLast.aVelocity[i];
            stOut.aEnable[i] := stLast.aEnable[i];
        END_FOR
        stOut.nPathId := 0;
        stOut.nNextPathId := 0;
    END_IF
    M_Starve := E_QueueEvent.Extrapolated;
    RETURN;
END_IF
(* 2. the stop latches: along the path when there is one, else per axis (frozen where extrapolation left it) *)
IF NOT bStopped THEN
    bStopped := TRUE;
    nStopRun := 0;
    stCounters.nQuickStops := stCounters.nQuickStops + 1;
    IF bBranch THEN
        stCounters.nPathStops := stCounters.nPathStops + 1;
    ELSE
        stCounters.nAxisStops := stCounters.nAxisStops + 1;
        IF bStopNow THEN
            nSteps := 0;
        ELSE
            nSteps := MIN(ULINT_TO_LINT(nAtTick) - nLastTick - 1, UDINT_TO_LINT(nExtrapolateTicks));
        END_IF
        FOR i := 1 TO GVL_Bridge.NUM_AXES DO
            stLast.aPosition[i] := stLast.aPosition[i]
                                   + F_Rint(fValue := stLast.aVelocity[i] * fPeriod * LINT_TO_LREAL(nSteps));
            stLast.aVelocity[i] := 0.0;
        END_FOR
        stLast.nPathId := 0;
        stLast.nNextPathId := 0;
        bLastIsApplied := FALSE;
        nLastTick := ULINT_TO_LINT(nAtTick);
    END_IF
    bStopNow := FALSE;
END_IF
IF bBranch AND NOT bBrAtRest THEN
    M_Advance(bBraking := TRUE);
    stCounters.nStopping := stCounters.nStopping + 1;
    IF bBrAtRest THEN               (* the EE is at rest on its path: hold there *)
        FOR i := 1 TO GVL_Bridge.NUM_AXES DO
            stLast.aPosition[i] := stOut.aPosition[i];
            stLast.aVelocity[i] := 0.0;
        END_FOR
        stLast.nPathId := 0;
        stLast.nNextPathId := 0;
        bLastIsApplied := FALSE;
        nLastTick := ULINT_TO_LINT(nAtTick);
    END_IF
    eLastEvent := E_QueueEvent.Stopping;
    M_Starve := E_QueueEvent.Stopping;
    RETURN;
END_IF
(* 3. held at rest with torque on, then the brakes *)
nStopRun := nStopRun + 1;
bAny := F_AnyEnabled(aEnable := stLast.aEnable);
IF nStopRun <= nHoldTicks AND bAny THEN
    stCounters.nHeld := stCounters.nHeld + 1;
    eLastEvent := E_QueueEvent.Held;
    stOut := stLast;
    M_Starve := E_QueueEvent.Held;
    RETURN;
END_IF
stCounters.nQuickStopTicks := stCounters.nQuickStopTicks + 1;
FOR i := 1 TO GVL_Bridge.NUM_AXES DO
    stOut.aPosition[i] := stLast.aPosition[i];
    stOut.aVelocity[i] := 0.0;
    stOut.aEnable[i] := FALSE;
END_FOR
stOut.nPathId := 0;
stOut.nNextPathId := 0;
eLastEvent := E_QueueEvent.QuickStop;
M_Starve := E_QueueEvent.QuickStop;
END_METHOD

METHOD M_Take : E_QueueEvent       (* SetpointQueue.push(nAtTick, stCmd) if bHave, then SetpointQueue.take(nAtTick) *)
VAR_INPUT
    nAtTick : ULINT;
    bHave : BOOL;                   (* the ring held the set-point stamped with this tick *)
    stCmd : ST_QueueCommand;
END_VAR
VAR
    i : INT;
    bAtRest : BOOL;
    bLastAny : BOOL;
END_VAR
nTick := nAtTick + 1;
bLastAny := F_AnyEnabled(aEnable := stLast.aEnable);
IF bStopped THEN
    bAtRest := (NOT bBranch OR bBrAtRest)
               AND (nStopRun >= MIN(GVL_DriveSide.ACK_AT_REST_TICKS, nHoldTicks) OR NOT bLastAny);
    IF bHave AND NOT F_AnyEnabled(aEnable := stCmd.aEnable) AND bAtRest THEN
        bStopped := FALSE;          (* acknowledged at rest: the controller disabled the drives *)
        sFault := '';
        FOR i := 1 TO GVL_Bridge.NUM_AXES DO
            aFeFaulted[i] := FALSE;
            aFeRun[i] := 0;
        END_FOR
        M_Take := M_Out(eEvent := M_Apply(nAtTick := nAtTick, stCmd := stCmd));
        RETURN;
    END_IF
    IF bHave THEN
        stCounters.nIgnoredInStop := stCounters.nIgnoredInStop + 1;
    END_IF
    M_Take := M_Out(eEvent := M_Starve(nAtTick := nAtTick));
    RETURN;
END_IF
IF bStopNow AND sFault <> '' THEN  (* a drive-side fault between cycles (the FE window) *)
    IF bHave THEN
        stCounters.nIgnoredInStop := stCounters.nIgnoredInStop + 1;
    END_IF
    M_Take := M_Out(eEvent := M_Starve(nAtTick := nAtTick));
    RETURN;
END_IF
IF bHave THEN
    IF NOT M_Implausible(nAtTick := nAtTick, stCmd := stCmd) THEN
        M_Take := M_Out(eEvent := M_Apply(nAtTick := nAtTick, stCmd := stCmd));
        RETURN;
    END_IF
    stCounters.nRefused := stCounters.nRefused + 1;
    bStopNow := TRUE;               (* the stream is not to be trusted: stop at once *)
    IF NOT bStarted OR NOT bLastAny THEN
        bStarted := TRUE;           (* nothing was moving: the latched stop holds the brakes *)
    END_IF
    M_Take := M_Out(eEvent := M_Starve(nAtTick := nAtTick));
    RETURN;
END_IF
IF NOT bStarted OR NOT bLastAny THEN
    eLastEvent := E_QueueEvent.Idle;    (* nothing enabled: nothing to keep fed *)
    stOut := stLast;
    M_Take := M_Out(eEvent := E_QueueEvent.Idle);
    RETURN;
END_IF
M_Take := M_Out(eEvent := M_Starve(nAtTick := nAtTick));
END_METHOD

METHOD M_StatusBits       (* SetpointQueue.with_status + _check_fe_window on the state that ends a cycle *)
VAR_INPUT
    eEvent : E_QueueEvent;                          (* what M_Take did for the cycle *)
    aFollowingError : ARRAY [1..8] OF DINT;         (* 0x60F4 of the state it ended in *)
    nStateTick : ULINT;
END_VAR
VAR_OUTPUT
    aBits : ARRAY [1..8] OF UINT;                   (* DriveState bits 1, 5-7 per axis *)
END_VAR
VAR
    i : INT;
    bAnyFaulted : BOOL;
    bNew : BOOL;
    nNew : INT;
    nBits : UINT;
END_VAR
(* _check_fe_window: an enabled axis beyond the window for nFeWindowTicks cycles in a row faults *)
IF fFeWindow > 0.0 THEN
    bAnyFaulted := FALSE;
    nNew := 0;
    FOR i := 1 TO GVL_Bridge.NUM_AXES DO
        IF stLast.aEnable[i] AND ABS(DINT_TO_LREAL(aFollowingError[i])) > fFeWindow THEN
            aFeRun[i] := aFeRun[i] + 1;
        ELSE
            aFeRun[i] := 0;
        END_IF
        bAnyFaulted := bAnyFaulted OR aFeFaulted[i];
        bNew := aFeRun[i] >= nFeWindowTicks AND NOT aFeFaulted[i];
        IF bNew AND nNew = 0 THEN
            nNew := i;
        END_IF
    END_FOR
    IF nNew > 0 AND NOT bAnyFaulted THEN
        aFeFaulted[nNew] := TRUE;
        stCounters.nFeWindowFaults := stCounters.nFeWindowFaults + 1;
        sFault := CONCAT(CONCAT('following error window on axis ', INT_TO_STRING(nNew)),
                         CONCAT(' at tick ', ULINT_TO_STRING(nStateTick)));
        bStopNow := TRUE;           (* the axis is not following: stop at once, along the path *)
    END_IF
END_IF
bAnyFaulted := FALSE;
FOR i := 1 TO GVL_Bridge.NUM_AXES DO
    bAnyFaulted := bAnyFaulted OR aFeFaulted[i];
END_FOR
CASE eEvent OF
    E_QueueEvent.Extrapolated:
        nBits := GVL_DriveSide.STATUS_SETPOINT_EXTRAPOLATED;
    E_QueueEvent.Held, E_QueueEvent.QuickStop, E_QueueEvent.Stopping:
        nBits := GVL_DriveSide.STATUS_QUICK_STOP;
ELSE
    nBits := 0;
END_CASE
IF sFault <> '' AND NOT bAnyFaulted THEN
    nBits := nBits OR GVL_DriveSide.STATUS_SETPOINT_REFUSED;
END_IF
FOR i := 1 TO GVL_Bridge.NUM_AXES DO
    aBits[i] := nBits;
    IF aFeFaulted[i] THEN
        aBits[i] := aBits[i] OR GVL_DriveSide.STATUS_FAULT;
    END_IF
END_FOR
END_METHOD

FUNCTION F_AnyEnabled : BOOL       (* numpy.any(enable) *)
VAR_INPUT
    aEnable : ARRAY [1..8] OF BOOL;
END_VAR
VAR
    i : INT;
END_VAR
F_AnyEnabled := FALSE;
FOR i := 1 TO GVL_Bridge.NUM_AXES DO
    F_AnyEnabled := F_AnyEnabled OR aEnable[i];
END_FOR
END_FUNCTION
