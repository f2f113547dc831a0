MODULE GcServer
    ! grindcell's move server: run as the main routine of task T_ROB1 in AUTO, motors on.
    ! The robot adapter (services/robot_adapter/abb/rws.py) drives it over Robot Web Services:
    !   1. it writes the target to gc_target (a jointtarget, degrees), then gc_request := gc_request + 1;
    !   2. this module sees the new request, checks the target against the joint bounds of the
    !      motion configuration, moves there with MoveAbsJ ... fine, and sets gc_done := gc_request;
    !   3. a target outside the bounds or a move that fails sets gc_error := gc_request and writes
    !      the reason to the event log (ErrWrite), which the adapter reports.
    ! gc_kind says what a request is: 0 a move to gc_target, 1 a sweep about the current pose.
    ! A sweep (profiles-mode calibration, docs/scanners.md): with ref the joints at the request
    ! (CJointT), the amplitude gc_sweep_dq (degrees, per axis) and the duration gc_sweep_s (s),
    ! the module checks ref + dq and ref - dq against the joint bounds and runs three MoveAbsJ ... fine
    ! with the \T time argument: to ref + dq in gc_sweep_s / 4, to ref - dq in gc_sweep_s / 2, back to
    ! ref in gc_sweep_s / 4 - the phases of ref + sin(2 pi t / T) dq at its extremes and zero
    ! crossings, a stop at each end, and in between the controller's own speed profile, not a sine.
    ! The motion takes at least gc_sweep_s (longer when an axis cannot make it in time, plus the
    ! settling of each fine point); the scanner side must take the motion from the controller's EGM
    ! stream, never from the sine. Done and error are reported as for a move.
    ! One request at a time; the adapter waits for gc_done or gc_error before the next one. A motion
    ! error that stops execution is seen by the adapter as RAPID stopped, with the event log's message.
    ! Tested against grindcell's RWS emulators only, not on a controller: the sweep has never run on
    ! RobotWare.

    PERS jointtarget gc_target := [[0,0,0,0,0,0],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];
    PERS num gc_request := 0;
    PERS num gc_done := 0;
    PERS num gc_error := 0;
    PERS num gc_kind := 0;
    PERS jointtarget gc_sweep_dq := [[0,0,0,0,0,0],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];
    PERS num gc_sweep_s := 1;
    PERS speeddata gc_speed := [200,100,5000,1000];

    VAR num gc_seen := 0;
    VAR num gc_lower{6};
    VAR num gc_upper{6};

    PROC main()
        gc_bounds;
        gc_seen := gc_request;
        gc_done := gc_request;
        WHILE TRUE DO
            WaitUntil gc_request <> gc_seen \PollRate:=0.04;
            gc_seen := gc_request;
            IF gc_kind = 1 THEN
                gc_sweep;
            ELSE
                gc_move;
            ENDIF
        ENDWHILE
    ENDPROC

    PROC gc_bounds()
        ! The joint bounds of the motion configuration (radians there), in degrees.
        VAR num bound;
        FOR i FROM 1 TO 6 DO
            ReadCfgData "/MOC/ARM/rob1_" + NumToStr(i, 0), "lower_joint_bound", bound;
            gc_lower{i} := bound * 180 / pi;
            ReadCfgData "/MOC/ARM/rob1_" + NumToStr(i, 0), "upper_joint_bound", bound;
            gc_upper{i} := bound * 180 / pi;
        ENDFOR
    ENDPROC

    FUNC bool gc_inside(num axis, num value)
        RETURN value >= gc_lower{axis} AND value <= gc_upper{axis};
    ENDFUNC

    FUNC num gc_axis(jointtarget jt, num axis)
        TEST axis
        CASE 1:
            RETURN jt.robax.rax_1;
        CASE 2:
            RETURN jt.robax.rax_2;
        CASE 3:
            RETURN jt.robax.rax_3;
        CASE 4:
            RETURN jt.robax.rax_4;
        CASE 5:
            RETURN jt.robax.rax_5;
        DEFAULT:
            RETURN jt.robax.rax_6;
        ENDTEST
    ENDFUNC

    FUNC bool gc_within(jointtarget jt, string title)
        ! Whether jt is inside the joint bounds; if not, the reason to the event log.
        FOR i FROM 1 TO 6 DO
            IF NOT gc_inside(i, gc_axis(jt, i)) THEN
                ErrWrite \W, title,
                    "request " + NumToStr(gc_seen, 0) + ": axis " + NumToStr(i, 0) + " at "
                    + NumToStr(gc_axis(jt, i), 4) + " deg" \RL2:="bounds " + NumToStr(gc_lower{i}, 4)
                    + " .. " + NumToStr(gc_upper{i}, 4) + " deg";
                RETURN FALSE;
            ENDIF
        ENDFOR
        RETURN TRUE;
    ENDFUNC

    FUNC jointtarget gc_offset(jointtarget ref, num sign)
        ! ref + sign * gc_sweep_dq on the robot axes.
        VAR jointtarget out;
        out := ref;
        out.robax.rax_1 := ref.robax.rax_1 + sign * gc_sweep_dq.robax.rax_1;
        out.robax.rax_2 := ref.robax.rax_2 + sign * gc_sweep_dq.robax.rax_2;
        out.robax.rax_3 := ref.robax.rax_3 + sign * gc_sweep_dq.robax.rax_3;
        out.robax.rax_4 := ref.robax.rax_4 + sign * gc_sweep_dq.robax.rax_4;
        out.robax.rax_5 := ref.robax.rax_5 + sign * gc_sweep_dq.robax.rax_5;
        out.robax.rax_6 := ref.robax.rax_6 + sign * gc_sweep_dq.robax.rax_6;
        RETURN out;
    ENDFUNC

    PROC gc_move()
        IF NOT gc_within(gc_target, "grindcell target outside joint bounds") THEN
            gc_error := gc_seen;
            RETURN;
        ENDIF
        MoveAbsJ gc_target, gc_speed, fine, tool0;
        gc_done := gc_seen;
    ERROR
        ErrWrite \W, "grindcell move failed", "request " + NumToStr(gc_seen, 0) + ": error "
            + NumToStr(ERRNO, 0);
        gc_error := gc_seen;
        RETURN;
    ENDPROC

    PROC gc_sweep()
        VAR jointtarget ref;
        VAR jointtarget plus;
        VAR jointtarget minus;
        IF gc_sweep_s <= 0 THEN
            ErrWrite \W, "grindcell sweep duration not positive", "request " + NumToStr(gc_seen, 0)
                + ": " + NumToStr(gc_sweep_s, 4) + " s";
            gc_error := gc_seen;
            RETURN;
        ENDIF
        ref := CJointT();
        plus := gc_offset(ref, 1);
        minus := gc_offset(ref, -1);
        IF NOT gc_within(plus, "grindcell sweep outside joint bounds") THEN
            gc_error := gc_seen;
            RETURN;
        ENDIF
        IF NOT gc_within(minus, "grindcell sweep outside joint bounds") THEN
            gc_error := gc_seen;
            RETURN;
        ENDIF
        MoveAbsJ plus, gc_speed \T:=gc_sweep_s / 4, fine, tool0;
        MoveAbsJ minus, gc_speed \T:=gc_sweep_s / 2, fine, tool0;
        MoveAbsJ ref, gc_speed \T:=gc_sweep_s / 4, fine, tool0;
        gc_done := gc_seen;
    ERROR
        ErrWrite \W, "grindcell sweep failed", "request " + NumToStr(gc_seen, 0) + ": error "
            + NumToStr(ERRNO, 0);
        gc_error := gc_seen;
        RETURN;
    ENDPROC
ENDMODULE
