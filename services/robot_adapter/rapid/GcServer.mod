MODULE GcServer
    ! grindcell's move server: run as the main routine of task T_ROB1 in AUTO, motors on.
    ! The robot adapter (services/robot_adapter/abb/rws.py) drives it over Robot Web Services:
    !   1. it writes the target to gc_target (a jointtarget, degrees), then gc_request := gc_request + 1;
    !   2. this module sees the new request, checks the target against the joint bounds of the
    !      motion configuration, moves there with MoveAbsJ ... fine, and sets gc_done := gc_request;
    !   3. a target outside the bounds or a move that fails sets gc_error := gc_request and writes
    !      the reason to the event log (ErrWrite), which the adapter reports.
    ! One request at a time; the adapter waits for gc_done or gc_error before the next one. A motion
    ! error that stops execution is seen by the adapter as RAPID stopped, with the event log's message.
    ! Tested against grindcell's RWS emulators only, not on a controller.

    PERS jointtarget gc_target := [[0,0,0,0,0,0],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];
    PERS num gc_request := 0;
    PERS num gc_done := 0;
    PERS num gc_error := 0;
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
            gc_move;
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

    FUNC num gc_axis(num axis)
        TEST axis
        CASE 1:
            RETURN gc_target.robax.rax_1;
        CASE 2:
            RETURN gc_target.robax.rax_2;
        CASE 3:
            RETURN gc_target.robax.rax_3;
        CASE 4:
            RETURN gc_target.robax.rax_4;
        CASE 5:
            RETURN gc_target.robax.rax_5;
        DEFAULT:
            RETURN gc_target.robax.rax_6;
        ENDTEST
    ENDFUNC

    PROC gc_move()
        FOR i FROM 1 TO 6 DO
            IF NOT gc_inside(i, gc_axis(i)) THEN
                ErrWrite \W, "grindcell target outside joint bounds",
                    "request " + NumToStr(gc_seen, 0) + ": axis " + NumToStr(i, 0) + " at "
                    + NumToStr(gc_axis(i), 4) + " deg" \RL2:="bounds " + NumToStr(gc_lower{i}, 4)
                    + " .. " + NumToStr(gc_upper{i}, 4) + " deg";
                gc_error := gc_seen;
                RETURN;
            ENDIF
        ENDFOR
        MoveAbsJ gc_target, gc_speed, fine, tool0;
        gc_done := gc_seen;
    ERROR
        ErrWrite \W, "grindcell move failed", "request " + NumToStr(gc_seen, 0) + ": error "
            + NumToStr(ERRNO, 0);
        gc_error := gc_seen;
        RETURN;
    ENDPROC
ENDMODULE
