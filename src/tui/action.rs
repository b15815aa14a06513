//! Everything a key, a click or a tick can ask of the app, with the names key maps use.

macro_rules! actions {
    ($($variant:ident = $name:literal, $help:literal;)*) => {
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum Action { $($variant),* }

        impl Action {
            pub const ALL: &'static [Action] = &[$(Action::$variant),*];

            pub fn name(self) -> &'static str {
                match self { $(Action::$variant => $name),* }
            }

            pub fn help(self) -> &'static str {
                match self { $(Action::$variant => $help),* }
            }

            pub fn from_name(name: &str) -> Option<Action> {
                Action::ALL.iter().copied().find(|a| a.name() == name)
            }
        }
    };
}

actions! {
    Quit = "quit", "quit (asks first if there are unsaved edits)";
    Help = "help", "show or hide this help";
    PlayPause = "play_pause", "play / pause";
    ShuttleForward = "shuttle_forward", "play forward; again: faster (2×, 4×, 8×)";
    ShuttleReverse = "shuttle_reverse", "play backward; again: faster";
    Stop = "stop", "stop";
    StepForward = "step_forward", "one frame forward";
    StepBack = "step_back", "one frame back";
    JumpForward = "jump_forward", "one second forward";
    JumpBack = "jump_back", "one second back";
    Start = "start", "first frame";
    End = "end", "last frame";
    MarkIn = "mark_in", "set the in mark here";
    MarkOut = "mark_out", "set the out mark here";
    ClearMarks = "clear_marks", "clear in and out marks";
    Trim = "trim", "make a clip from in to out that plays as they do (saved in clips/)";
    TrimToMarks = "trim_to_marks", "trim this clip to the marks (undoable); again, or with no marks, keep every frame again";
    AddKey = "add_key", "add a keyframe here";
    DeleteKey = "delete_key", "delete the keyframe here";
    NextKey = "next_key", "next keyframe";
    PrevKey = "prev_key", "previous keyframe";
    MoveKeyLater = "move_key_later", "move the keyframe here one frame later (it holds the pose of the frame it moves to)";
    MoveKeyEarlier = "move_key_earlier", "move the keyframe here one frame earlier";
    CycleInterp = "cycle_interp", "change the interpolation of the keyframe here";
    SelectLimb = "select_limb", "select the next limb (for plane edits)";
    CyclePlane = "cycle_plane", "change the selected limb's plane mode (sensor, pole, continuity)";
    SwivelPlus = "swivel_plus", "swivel the selected limb's plane +5°";
    SwivelMinus = "swivel_minus", "swivel the selected limb's plane −5°";
    Undo = "undo", "undo";
    Redo = "redo", "redo";
    Save = "save", "save the clip";
    NextView = "next_view", "view: front, side, top, orbit";
    ZoomIn = "zoom_in", "zoom in";
    ZoomOut = "zoom_out", "zoom out";
    Follow = "follow", "follow the root on/off";
    OrbitLeft = "orbit_left", "turn the orbit view left";
    OrbitRight = "orbit_right", "turn the orbit view right";
    NextJoint = "next_joint", "plot the next joint (X/Y/Z graph and path)";
    PrevJoint = "prev_joint", "plot the previous joint";
    ToggleGhost = "toggle_ghost", "raw sensor ghost on/off";
    HiRes = "hires", "the figure as a sixel, kitty or iTerm2 picture (where the terminal shows one) or half blocks";
    TogglePath = "toggle_path", "joint path on/off";
    ScreenCalibrate = "screen_calibrate", "Calibrate screen";
    ScreenRecord = "screen_record", "Record screen";
    ScreenEdit = "screen_edit", "Edit screen";
    ScreenExport = "screen_export", "Export screen";
    NextScreen = "next_screen", "next screen";
    PrevScreen = "prev_screen", "previous screen";
    NextClip = "next_clip", "open the next clip of the session";
    Confirm = "confirm", "run the screen's main job (export, calibrate, record start/stop)";
    Record = "record", "start or stop recording a take from the device";
    Simulator = "simulator", "start the built-in tracker simulator (replays this session) as the device";
    CycleFormat = "cycle_format", "export format: JSON or BVH";
    TakeSwap = "take_swap", "take the first sensor map a calibration offers when the sensors look swapped, and calibrate again";
    TakeSwapFacing = "take_swap_facing", "take the second sensor map offered, and calibrate again";
    Cancel = "cancel", "close a prompt or the help";
}
