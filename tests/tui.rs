//! The TUI drawn into ratatui's TestBackend from the real app state and the bundled demo:
//! what a user sees at 80×24 and larger, and what keys do.

mod common;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::style::Color;
use septet::render::cells::ColorDepth;
use septet::session::Session;
use septet::skeleton::Joint;
use septet::tui::action::Action;
use septet::tui::app::App;
use septet::tui::keymap::KeyMap;
use septet::tui::screens::Screen;
use septet::tui::theme::Theme;
use septet::tui::ui;

/// The demo session copied somewhere writable.
fn demo() -> (tempfile::TempDir, App) {
    common::demo_app(ColorDepth::TrueColor)
}

/// The TUI on the session in `dir`, as it starts by default.
fn app_on(dir: &std::path::Path) -> App {
    App::new(
        Session::open(dir).unwrap(),
        KeyMap::default(),
        Theme::dark(),
        ColorDepth::TrueColor,
    )
}

/// Sets the in mark at frame `a` and the out mark at `b`, as i and o there do.
fn select(app: &mut App, a: f64, b: f64) {
    app.shared.seek(a);
    app.update(Action::MarkIn);
    app.shared.seek(b);
    app.update(Action::MarkOut);
}

/// Asserts that the status line says `words`.
#[track_caller]
fn says(app: &App, words: &str) {
    assert!(app.shared.status.contains(words), "{}", app.shared.status);
}

fn render(app: &mut App, w: u16, h: u16) -> (String, ratatui::buffer::Buffer) {
    let mut term = Terminal::new(TestBackend::new(w, h)).unwrap();
    let mut canvas = septet::tui::widgets::scene::Canvas::default();
    term.draw(|f| ui::draw(f, app, &mut canvas)).unwrap();
    let buf = term.backend().buffer().clone();
    let text = (0..h)
        .map(|y| {
            (0..w)
                .map(|x| buf[(x, y)].symbol().to_string())
                .collect::<String>()
        })
        .collect::<Vec<_>>()
        .join("\n");
    (text, buf)
}

#[test]
fn demo_opens_on_the_edit_screen_with_a_figure() {
    let (_d, mut app) = demo();
    assert!(app.shared.loaded.is_some(), "the demo has a clip");
    assert!(app.shared.playing, "the demo plays at once");
    let (text, buf) = render(&mut app, 100, 30);
    assert!(
        text.contains("1 Calibrate") && text.contains("3 Edit") && text.contains("4 Export"),
        "{text}"
    );
    assert!(text.contains("frame 0/342"), "{text}");
    // The preview: half blocks with the figure's colours among the background.
    let fig = Theme::dark().figure;
    let bg = Color::Rgb(fig.background[0], fig.background[1], fig.background[2]);
    let mut lit = 0;
    for y in 1..27 {
        for x in 0..60 {
            let c = &buf[(x, y)];
            if c.symbol() == "▀" && (c.fg != bg || c.bg != bg) {
                lit += 1;
            }
        }
    }
    assert!(lit > 40, "the figure and floor light up {lit} cells");
}

/// Every box drawn whole: each ┌ has its ┐ on the same row, and every top right corner a
/// bottom right one (a chart's axis corner └ has no partner, so left corners are not counted).
fn boxes_are_whole(text: &str) -> Result<(), String> {
    for (y, line) in text.lines().enumerate() {
        if line.matches('┌').count() != line.matches('┐').count() {
            return Err(format!("row {y} has a box cut off: {line}"));
        }
    }
    if text.matches('┐').count() != text.matches('┘').count() {
        return Err("a box has lost its bottom".into());
    }
    Ok(())
}

#[test]
fn every_screen_fits_every_size_without_cutting_text() {
    let (_d, mut app) = demo();
    app.update(Action::Stop);
    for (w, h) in [(80, 24), (120, 40), (200, 60), (60, 15)] {
        for (s, must) in [
            (Screen::Edit, vec!["frame 0/342", "planes"]),
            (
                Screen::Calibrate,
                vec![
                    "enter: calibrate again from standing.csv",
                    "actor: actor.json",
                ],
            ),
            (Screen::Record, vec!["7 right ankle", "Takes (1)"]),
            (
                Screen::Export,
                vec!["will write exports/walk", "[ export ]"],
            ),
        ] {
            app.screen = s;
            let (text, _) = render(&mut app, w, h);
            let lines: Vec<&str> = text.lines().collect();
            assert!(
                lines[0].contains("4 Export"),
                "{w}×{h} {s:?}: tab bar: {}",
                lines[0]
            );
            assert!(
                lines[h as usize - 2].ends_with("? help")
                    || lines[h as usize - 2].contains("? help "),
                "{w}×{h} {s:?}: hint bar: {}",
                lines[h as usize - 2]
            );
            if h >= 24 {
                for m in must {
                    assert!(
                        text.contains(m),
                        "{w}×{h} {s:?}: {m:?} not whole on screen:\n{text}"
                    );
                }
            }
            boxes_are_whole(&text).unwrap_or_else(|e| panic!("{w}×{h} {s:?}: {e}\n{text}"));
        }
    }
}

/// At 80×24 the Edit hint bar offers what an editor does every minute (trim, undo, save) and how
/// to leave, a status message longer than a row wraps whole onto the rows above, and help's
/// last line is whole (the help spans the width at 80 columns).
#[test]
fn at_80_columns_hints_status_and_help_are_whole() {
    use ratatui::crossterm::event::KeyCode;
    let (_d, mut app) = demo();
    app.update(Action::Stop);
    app.screen = Screen::Edit;
    let said = "could not write /home/operator/capture/sessions/2026-12-22/exports/walk.bvh: \
                no space left on device (nothing of the clip was lost) END";
    app.shared.status = said.into();
    let (text, _) = render(&mut app, 80, 24);
    let lines: Vec<&str> = text.lines().collect();
    let hints = lines[21];
    for k in [
        "space play",
        "j k l shuttle",
        "T clip",
        "u undo",
        "^S save",
        "i o mark",
        "q quit",
        "? help",
    ] {
        assert!(hints.contains(k), "{k:?} not on the hint bar: {hints}");
    }
    let shown = format!("{} {}", lines[22].trim_end(), lines[23].trim_end());
    assert_eq!(shown, said, "the status wraps whole:\n{text}");
    // Its own lines stay lines; what three rows cannot hold ends in an ellipsis.
    app.shared.status = "calibration: good\n  warning: the left wrist moved".into();
    let (text, _) = render(&mut app, 80, 24);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[22].trim_end(), "calibration: good", "{text}");
    assert_eq!(lines[23].trim(), "warning: the left wrist moved", "{text}");
    app.shared.status = "word ".repeat(100);
    let (text, _) = render(&mut app, 80, 24);
    let lines: Vec<&str> = text.lines().collect();
    assert!(
        lines[20].contains("? help") && lines[23].trim_end().ends_with("… (? shows it all)"),
        "{text}"
    );
    // The help shows it whole: every one of its hundred words, on the first page.
    let long = app.shared.status.clone();
    app.tick(0.0);
    app.update(Action::Help);
    let (help, _) = render(&mut app, 80, 24);
    assert!(help.contains("last messages, newest first"), "{help}");
    let words_shown = help.matches("word").count();
    assert!(words_shown >= 100, "{words_shown} of 100 words: {help}");
    app.update(Action::Help);
    assert_eq!(app.shared.said.back(), Some(&long));
    app.shared.status.clear();
    app.update(Action::Help);
    app.key(&key(KeyCode::End));
    let (help, _) = render(&mut app, 80, 24);
    // Its last line whole, wrapped or not (full width at 80 columns).
    assert!(
        help.contains("drag a [ or ] mark")
            || (help.contains("drag a [ or ]") && help.contains("│mark ")),
        "{help}"
    );
}

#[test]
fn help_fits_any_size_and_scrolls_and_searches() {
    use ratatui::crossterm::event::KeyCode;
    let (_d, mut app) = demo();
    app.update(Action::Help);
    let (text, _) = render(&mut app, 60, 15);
    assert!(
        text.contains("1–") && text.contains(" of "),
        "a footer says where: {text}"
    );
    boxes_are_whole(&text).unwrap();
    let first = text.lines().nth(2).unwrap().to_string();
    app.key(&key(KeyCode::PageDown));
    let (scrolled, _) = render(&mut app, 60, 15);
    assert_ne!(scrolled.lines().nth(2).unwrap(), first, "page down scrolls");
    app.key(&key(KeyCode::Char('/')));
    for c in "keyframe".chars() {
        app.key(&key(KeyCode::Char(c)));
    }
    let (found, _) = render(&mut app, 60, 15);
    assert!(found.contains("add a keyframe here"), "{found}");
    assert!(
        !found.contains("play / pause"),
        "the search narrows the list: {found}"
    );
    // At 120×40 the list is one column: no description runs into another.
    app.key(&key(KeyCode::Esc));
    let (wide, _) = render(&mut app, 120, 40);
    assert!(
        wide.contains("quit (asks first if there are unsaved edits)"),
        "{wide}"
    );
    app.update(Action::Help);
    assert!(!app.help.open);
}

#[test]
fn the_quit_prompt_takes_y_n_and_esc_and_nothing_else() {
    use ratatui::crossterm::event::KeyCode;
    let (d, mut app) = demo();
    app.update(Action::Stop);
    app.shared.seek(30.0);
    app.update(Action::AddKey);
    app.update(Action::Quit);
    assert!(app.prompt.is_some());
    app.key(&key(KeyCode::Char('x')));
    assert!(
        app.prompt.is_some() && !app.quit,
        "a stray key decides nothing"
    );
    app.key(&key(KeyCode::Char('n')));
    assert!(app.prompt.is_none() && !app.quit, "n stays");
    app.update(Action::Quit);
    app.key(&key(KeyCode::Esc));
    assert!(app.prompt.is_none() && !app.quit, "esc stays");
    app.update(Action::Quit);
    app.key(&key(KeyCode::Char('y')));
    assert!(app.quit, "y saves and quits");
    let saved = septet::clip::Clip::read(&d.path().join("clips/walk.json")).unwrap();
    assert_eq!(saved.extra["edits"]["keys"].as_array().unwrap().len(), 1);
}

/// Ctrl-C pressed twice (once to quit, once at the prompt) gets the operator out as a
/// SIGINT would: the edits saved, none lost.
#[test]
fn ctrl_c_at_the_quit_prompt_saves_and_quits() {
    use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
    let (d, mut app) = demo();
    app.update(Action::Stop);
    app.shared.seek(30.0);
    app.update(Action::AddKey);
    let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
    app.key(&ctrl_c);
    assert!(app.prompt.is_some() && !app.quit, "the first ctrl-c asks");
    app.key(&ctrl_c);
    assert!(app.quit, "the second quits: {}", app.shared.status);
    let saved = septet::clip::Clip::read(&d.path().join("clips/walk.json")).unwrap();
    assert_eq!(saved.extra["edits"]["keys"].as_array().unwrap().len(), 1);
}

#[test]
fn without_colour_the_figure_reads_by_shape_and_the_selection_by_reverse_video() {
    let (_dir, mut app) = common::demo_app(ColorDepth::Mono);
    app.update(Action::Stop);
    select(&mut app, 60.0, 180.0);
    let (text, buf) = render(&mut app, 100, 30);
    let cells: Vec<&ratatui::buffer::Cell> = buf.content().iter().collect();
    assert!(
        cells
            .iter()
            .all(|c| c.fg == Color::Reset && c.bg == Color::Reset),
        "no colour anywhere"
    );
    let blocks = text
        .chars()
        .filter(|c| matches!(c, '█' | '▀' | '▄'))
        .count();
    assert!(
        blocks > 30,
        "the figure is drawn in blocks: {blocks}\n{text}"
    );
    let reversed = cells
        .iter()
        .filter(|c| c.symbol() == "━" && c.modifier.contains(ratatui::style::Modifier::REVERSED))
        .count();
    assert!(reversed > 10, "the selection is in reverse video");
}

#[test]
fn playback_advances_and_shuttles() {
    let (_d, mut app) = demo();
    app.tick(0.5);
    assert_eq!(app.shared.current(), 60, "half a second at 120 fps");
    // Already playing forward: each L doubles.
    app.update(Action::ShuttleForward);
    assert_eq!(app.shared.speed, 2.0);
    app.update(Action::ShuttleForward);
    assert_eq!(app.shared.speed, 4.0);
    app.update(Action::ShuttleReverse);
    assert_eq!(app.shared.speed, -1.0);
    app.update(Action::Stop);
    let k = app.shared.current();
    app.tick(1.0);
    assert_eq!(app.shared.current(), k, "stopped");
    app.update(Action::StepForward);
    assert_eq!(app.shared.current(), k + 1);
    app.update(Action::End);
    assert_eq!(app.shared.current(), 342);
    app.update(Action::Start);
    assert_eq!(app.shared.current(), 0);
}

/// A trimmed clip plays, starts and ends within what it keeps (the frames cut off are not
/// the clip's any more: only `septet edit --untrim` brings them back).
#[test]
fn a_trimmed_clip_plays_and_navigates_within_what_it_keeps() {
    let (_d, mut app) = demo();
    app.shared.edit(|e| e.trim = Some((100, 200)));
    app.update(Action::Start);
    assert_eq!(app.shared.current(), 100);
    app.update(Action::End);
    assert_eq!(app.shared.current(), 200);
    app.update(Action::PlayPause);
    for _ in 0..40 {
        app.tick(0.05);
        let k = app.shared.current();
        assert!((100..=200).contains(&k), "played to frame {k}");
    }
    app.update(Action::Stop);
    app.update(Action::JumpBack);
    app.update(Action::JumpBack);
    assert_eq!(app.shared.current(), 100, "a jump back stops at the trim");
}

/// A session whose first clip is damaged opens the next one that reads, and says which it
/// could not (the Edit screen stayed empty until `n`).
#[test]
fn a_damaged_first_clip_is_named_and_the_next_one_opened() {
    let dir = tempfile::tempdir().unwrap();
    common::copy_dir(&septet::session::demo_dir(), dir.path());
    let walk = std::fs::read(dir.path().join("clips/walk.json")).unwrap();
    std::fs::write(dir.path().join("clips/a_cut.json"), &walk[..walk.len() / 2]).unwrap();
    let app = app_on(dir.path());
    assert!(app.shared.loaded.is_some(), "{}", app.shared.status);
    let status = &app.shared.status;
    assert!(
        status.contains("a_cut.json") && status.contains("opened clips/walk.json instead"),
        "{status}"
    );
}

/// A big first clip that fails only once it is read in the background is named too, and the
/// next clip that reads is opened (the Edit screen stayed empty).
#[test]
fn a_big_first_clip_that_fails_in_the_background_gives_way_to_the_next() {
    let dir = tempfile::tempdir().unwrap();
    common::copy_dir(&septet::session::demo_dir(), dir.path());
    let cut = dir.path().join("clips/a_long.json");
    big_walk(dir.path(), &cut);
    let bytes = std::fs::read(&cut).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() * 9 / 10]).unwrap();
    let mut app = app_on(dir.path());
    assert!(
        app.shared.loaded.is_none(),
        "the big clip reads in the background"
    );
    let start = std::time::Instant::now();
    while app.shared.loaded.is_none() {
        app.tick(1.0 / 60.0);
        assert!(
            start.elapsed().as_secs() < 60,
            "a clip opens: {}",
            app.shared.status
        );
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let status = &app.shared.status;
    assert!(
        status.contains("a_long.json") && status.contains("opened clips/walk.json instead"),
        "{status}"
    );
    assert!(
        app.shared
            .loaded
            .as_ref()
            .unwrap()
            .path
            .ends_with("clips/walk.json")
    );
}

/// Switching clips saves the one left and keeps its undo steps: back on it, `u` undoes what
/// was done before the switch ("nothing to undo" before).
#[test]
fn a_clip_left_and_opened_again_keeps_its_undo_steps_and_playhead() {
    let (_d, mut app) = demo();
    app.update(Action::Stop);
    app.shared.seek(60.0);
    app.update(Action::AddKey);
    assert_eq!(app.shared.edits().unwrap().keys.len(), 1);
    // The demo has one clip: the next clip is the same one, read again from its file.
    app.update(Action::NextClip);
    assert!(!app.shared.dirty, "saved on the way out");
    assert_eq!(
        app.shared.edits().unwrap().keys.len(),
        1,
        "read back with its key"
    );
    assert_eq!(app.shared.current(), 60, "the playhead where it was left");
    app.update(Action::Undo);
    assert!(
        app.shared.status.starts_with("undid \"key at "),
        "{}",
        app.shared.status
    );
    assert!(app.shared.edits().unwrap().keys.is_empty());
    app.update(Action::Redo);
    assert_eq!(app.shared.edits().unwrap().keys.len(), 1);
}

/// The demo with a key added to a clip whose file has been replaced by a folder: a save in
/// place fails, as on a read-only session or a full disk.
fn demo_with_a_key_it_cannot_save() -> (tempfile::TempDir, App) {
    let (d, mut app) = demo();
    app.update(Action::Stop);
    app.shared.seek(60.0);
    app.update(Action::AddKey);
    let file = d.path().join("clips/walk.json");
    std::fs::remove_file(&file).unwrap();
    std::fs::create_dir(&file).unwrap();
    (d, app)
}

/// Where the clip left cannot be saved (its file replaced by a folder here), switching
/// clips keeps it open with its edits, and says why (it used to open the next and drop them).
#[test]
fn a_clip_whose_save_fails_is_not_left() {
    let (_d, mut app) = demo_with_a_key_it_cannot_save();
    app.update(Action::NextClip);
    assert!(app.shared.dirty, "{}", app.shared.status);
    says(&app, "stays open");
    assert_eq!(app.shared.edits().unwrap().keys.len(), 1);
    // Told to stop now (SIGTERM), the TUI keeps the edits where a write still goes.
    let kept = app.shared.save_elsewhere().unwrap();
    let back = septet::clip::Clip::read(&kept).unwrap();
    #[cfg(unix)]
    let mode = {
        use std::os::unix::fs::PermissionsExt;
        std::fs::metadata(&kept).unwrap().permissions().mode() & 0o777
    };
    let _ = std::fs::remove_file(&kept);
    // A file the operator is told to keep has the mode any new file gets, not 0600.
    #[cfg(unix)]
    {
        // The umask of this process, as the kernel states it (setting it to read it back would
        // race the other tests' files).
        let status = std::fs::read_to_string("/proc/self/status").unwrap();
        let umask = status
            .lines()
            .find_map(|l| l.strip_prefix("Umask:"))
            .map(|v| u32::from_str_radix(v.trim(), 8).unwrap())
            .unwrap();
        assert_eq!(mode, 0o666 & !umask, "{:o}", mode);
    }
    assert!(
        kept.file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("septet-unsaved-walk"),
        "{}",
        kept.display()
    );
    let edits = back.extra.get("edits").expect("the edits are kept");
    assert_eq!(edits["keys"].as_array().unwrap().len(), 1, "{edits}");
}

/// Each screen's list of the actions it takes is whole: every action its `update` takes is on
/// it, so a key pressed on another screen names where it works (a plane key on the Export
/// screen said it "does nothing").
#[test]
fn every_action_a_screen_takes_is_on_its_list() {
    use septet::tui::screens::Component;
    // Left out: actions that start a device, a simulator process or a job.
    let skipped = [
        Action::Simulator,
        Action::Record,
        Action::Confirm,
        Action::Quit,
    ];
    for screen in Screen::ALL {
        let (_d, mut app) = demo();
        app.update(Action::Stop);
        for &a in Action::ALL.iter().filter(|a| !skipped.contains(a)) {
            let s = &mut app.shared;
            let (taken, listed) = match screen {
                Screen::Calibrate => (app.calibrate.update(a, s), app.calibrate.handles()),
                Screen::Record => (app.record.update(a, s), app.record.handles()),
                Screen::Edit => (app.edit.update(a, s), app.edit.handles()),
                Screen::Export => (app.export.update(a, s), app.export.handles()),
            };
            assert!(
                !taken || listed.contains(&a),
                "{} takes {a:?} but does not list it",
                screen.title()
            );
        }
    }
    let (_d, mut app) = demo();
    app.screen = Screen::Export;
    app.update(Action::CyclePlane);
    says(&app, "works on the Edit screen");
}

/// A key for another screen says which screen it works on (it named the current one).
#[test]
fn a_key_for_another_screen_names_that_screen() {
    let (_d, mut app) = demo();
    app.update(Action::CycleFormat);
    says(&app, "works on the Export screen");
    // Enter runs the calibration, starts or stops a take, and exports.
    app.update(Action::Confirm);
    assert!(
        app.shared
            .status
            .contains("works on the Calibrate, Record and Export screens"),
        "{}",
        app.shared.status
    );
}

/// Exports run on their own thread: tick until it reports.
fn finish_export(app: &mut App) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while app.export.job.is_some() && std::time::Instant::now() < deadline {
        app.tick(0.0);
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert!(app.export.job.is_none(), "the export finishes");
}

#[test]
fn marks_trim_into_a_clip_and_export_writes_files() {
    let (d, mut app) = demo();
    app.update(Action::Stop);
    select(&mut app, 10.0, 130.0);
    app.update(Action::Trim);
    let trimmed = d.path().join("clips/walk_10-130.json");
    assert!(trimmed.exists(), "{}", app.shared.status);
    let c = septet::clip::Clip::read(&trimmed).unwrap();
    assert_eq!(c.frames.len(), 121);
    // The same marks again make a second clip: the first (edited since, say) is kept.
    let first = std::fs::read(&trimmed).unwrap();
    app.update(Action::Trim);
    let again = d.path().join("clips/walk_10-130-2.json");
    assert!(again.exists(), "{}", app.shared.status);
    assert!(app.shared.status.contains("walk_10-130-2.json"));
    assert_eq!(
        std::fs::read(&trimmed).unwrap(),
        first,
        "the first clip is kept"
    );
    app.update(Action::ScreenExport);
    app.update(Action::Confirm);
    finish_export(&mut app);
    // The selection is what is exported, and the file is named for it.
    assert!(
        d.path().join("exports/walk_10-130.json").exists(),
        "{}",
        app.shared.status
    );
    assert!(
        app.shared
            .status
            .starts_with("exported frames 10–130 (121 frames)"),
        "{}",
        app.shared.status
    );
    app.update(Action::CycleFormat);
    app.update(Action::Confirm);
    finish_export(&mut app);
    let bvh = std::fs::read_to_string(d.path().join("exports/walk_10-130.bvh")).unwrap();
    assert!(
        bvh.starts_with("HIERARCHY") && bvh.contains("Frames: 121"),
        "{}",
        app.shared.status
    );
}

/// A key as the terminal sends it.
fn key(code: ratatui::crossterm::event::KeyCode) -> ratatui::crossterm::event::KeyEvent {
    ratatui::crossterm::event::KeyEvent::new(code, ratatui::crossterm::event::KeyModifiers::NONE)
}

#[test]
fn the_export_screen_offers_every_choice_and_says_what_it_will_write() {
    use ratatui::crossterm::event::KeyCode;
    let (d, mut app) = demo();
    app.update(Action::ScreenExport);
    // Walk up to the format row and make it BVH, then the frame rate to 24 fps (past NTSC
    // film's 23.976).
    for _ in 0..6 {
        app.key(&key(KeyCode::Up));
    }
    app.key(&key(KeyCode::Right));
    app.key(&key(KeyCode::Down));
    app.key(&key(KeyCode::Right));
    let (text, _) = render(&mut app, 100, 30);
    assert!(text.contains("23.976 fps (resampled)"), "{text}");
    app.key(&key(KeyCode::Right));
    // Units to metres, rotation order to ZYX.
    app.key(&key(KeyCode::Down));
    app.key(&key(KeyCode::Right));
    app.key(&key(KeyCode::Down));
    app.key(&key(KeyCode::Right));
    // The file name typed over the suggestion.
    app.key(&key(KeyCode::Down));
    app.key(&key(KeyCode::Down));
    app.key(&key(KeyCode::Enter));
    for _ in 0..20 {
        app.key(&key(KeyCode::Backspace));
    }
    for c in "for_blender".chars() {
        app.key(&key(KeyCode::Char(c)));
    }
    app.key(&key(KeyCode::Enter));
    let (text, _) = render(&mut app, 100, 30);
    assert!(
        text.contains("will write exports/for_blender.bvh: 69 frames at 24 fps, BVH in m, ZYX"),
        "{text}"
    );
    app.update(Action::Confirm);
    finish_export(&mut app);
    let bvh = std::fs::read_to_string(d.path().join("exports/for_blender.bvh")).unwrap();
    assert!(bvh.contains("Frames: 69"), "{}", app.shared.status);
    assert!(bvh.contains("Frame Time: 0.041666"), "24 fps");
    assert!(bvh.contains("Zrotation Yrotation Xrotation"), "ZYX");
}

#[test]
fn the_export_name_is_a_file_name_with_its_extension_shown_as_typed() {
    use ratatui::crossterm::event::KeyCode;
    let (_d, mut app) = demo();
    app.update(Action::ScreenExport);
    // The screen opens on its last row (export); the name is the one above.
    app.key(&key(KeyCode::Up));
    app.key(&key(KeyCode::Enter));
    for _ in 0..20 {
        app.key(&key(KeyCode::Backspace));
    }
    for c in "../clips".chars() {
        app.key(&key(KeyCode::Char(c)));
    }
    says(&app, "a file name alone");
    // The preview follows the typing, before Enter.
    let (text, _) = render(&mut app, 100, 30);
    assert!(text.contains("will write exports/clips.json"), "{text}");
    for c in ".BVH".chars() {
        app.key(&key(KeyCode::Char(c)));
    }
    app.key(&key(KeyCode::Enter));
    let (text, _) = render(&mut app, 100, 30);
    // The other format's extension typed asks for that format, and says so.
    assert!(text.contains("will write exports/clips.bvh"), "{text}");
    // The name as it stands is said whole once typed: the refused `../` is not in it.
    says(
        &app,
        "the export is named exports/clips.bvh, so the format is BVH",
    );
    app.update(Action::CycleFormat);
    // Typed again and emptied: the preview names the clip's own name, which Enter gives (it
    // went on naming clips.json, and walk.json was written).
    app.key(&key(KeyCode::Enter));
    for _ in 0..20 {
        app.key(&key(KeyCode::Backspace));
    }
    let (text, _) = render(&mut app, 100, 30);
    assert!(text.contains("will write exports/walk.json"), "{text}");
    app.key(&key(KeyCode::Enter));
    let (text, _) = render(&mut app, 100, 30);
    assert!(text.contains("will write exports/walk.json"), "{text}");
}

#[test]
fn undo_redo_and_the_quit_prompt() {
    let (_d, mut app) = demo();
    app.update(Action::Stop);
    app.shared.seek(50.0);
    app.update(Action::AddKey);
    app.update(Action::CycleInterp);
    assert_eq!(app.shared.edits().unwrap().keys.len(), 1);
    assert_eq!(
        app.shared.edits().unwrap().keys[0].interp,
        septet::clip::interp::Interp::EaseInOut
    );
    app.update(Action::Undo);
    // Each step says which edit it took back or brought back.
    assert!(
        app.shared.status.starts_with("undid \"key at ") && app.shared.status.contains(" → "),
        "{}",
        app.shared.status
    );
    app.update(Action::Undo);
    assert!(
        app.shared.status.starts_with("undid \"key at ") && app.shared.status.ends_with(" added\""),
        "{}",
        app.shared.status
    );
    assert!(app.shared.edits().unwrap().keys.is_empty());
    app.update(Action::Redo);
    assert!(
        app.shared.status.starts_with("redid \"key at ") && app.shared.status.ends_with(" added\""),
        "{}",
        app.shared.status
    );
    assert_eq!(app.shared.edits().unwrap().keys.len(), 1);
    app.update(Action::Quit);
    assert!(app.prompt.is_some() && !app.quit, "unsaved work asks first");
    app.update(Action::Cancel);
    assert!(app.prompt.is_none() && !app.quit);
    app.update(Action::Save);
    app.update(Action::Quit);
    assert!(app.quit, "saved work quits at once");
}

#[test]
fn a_swivel_edit_moves_the_elbow_over_the_marked_range_only() {
    let (_d, mut app) = demo();
    app.update(Action::Stop);
    let all = |app: &App| {
        (0..app.shared.frame_count())
            .map(|k| app.shared.positions_at(k).unwrap())
            .collect::<Vec<_>>()
    };
    let before = all(&app);
    select(&mut app, 100.0, 250.0);
    for _ in 0..8 {
        app.update(Action::SwivelPlus);
    }
    let after = &all(&app);
    let e = septet::skeleton::Joint::LeftElbow.index();
    let w = septet::skeleton::Joint::LeftWrist.index();
    assert!(
        (before[175][e] - after[175][e]).length() > 0.03,
        "elbow swivels inside the range"
    );
    assert!(
        (before[175][w] - after[175][w]).length() < 0.01,
        "the wrist stays"
    );
    assert!(
        (before[50][e] - after[50][e]).length() < 1e-9,
        "outside the range nothing changes"
    );
    for _ in 0..8 {
        app.update(Action::Undo);
    }
    let undone = &all(&app);
    assert!(
        // The re-solve matches the file's frames to their rounding (0.01 mm, 1e-6).
        (before[175][e] - undone[175][e]).length() < 2e-5,
        "undo restores the solve: {:e} m",
        (before[175][e] - undone[175][e]).length()
    );
}

#[test]
fn mouse_clicks_tabs_and_scrubs_the_timeline() {
    let (_d, mut app) = demo();
    render(&mut app, 100, 30);
    let (a, _) = app.shared.hit.tabs[0];
    septet::tui::handle_mouse(
        &mut app,
        ratatui::crossterm::event::MouseEventKind::Down(
            ratatui::crossterm::event::MouseButton::Left,
        ),
        a + 1,
        0,
    );
    assert_eq!(app.screen, Screen::Calibrate);
    app.screen = Screen::Edit;
    render(&mut app, 100, 30);
    let t = app.shared.hit.timeline;
    septet::tui::handle_mouse(
        &mut app,
        ratatui::crossterm::event::MouseEventKind::Down(
            ratatui::crossterm::event::MouseButton::Left,
        ),
        t.x + t.width / 2,
        t.y,
    );
    assert!(!app.shared.playing);
    assert!(
        (app.shared.current() as i64 - 171).abs() <= 2,
        "half way: {}",
        app.shared.current()
    );
}

#[test]
fn a_big_clip_opens_in_the_background_and_arrives_whole() {
    let (_d, mut app) = demo();
    let frames = app.shared.frame_count();
    app.shared.loaded = None;
    app.shared.open_clip_in_background(0);
    assert!(
        app.shared.loading.is_some() && app.shared.status.starts_with("opening"),
        "{}",
        app.shared.status
    );
    // The screen still draws while it opens, saying so.
    let (text, _) = render(&mut app, 100, 30);
    assert!(text.contains("opening"), "{text}");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while app.shared.loading.is_some() && std::time::Instant::now() < deadline {
        app.tick(0.0);
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert!(app.shared.loading.is_none(), "it opens");
    assert_eq!(app.shared.frame_count(), frames);
    assert!(
        app.shared.status.starts_with("opened"),
        "{}",
        app.shared.status
    );
}

#[test]
fn switching_clips_keeps_unsaved_edits() {
    let (d, mut app) = demo();
    // A second clip in the session to switch to.
    std::fs::copy(
        d.path().join("clips/walk.json"),
        d.path().join("clips/walk2.json"),
    )
    .unwrap();
    let mut app2 = app_on(d.path());
    std::mem::swap(&mut app, &mut app2);
    app.update(Action::Stop);
    app.shared.seek(40.0);
    app.update(Action::AddKey);
    assert!(app.shared.dirty);
    let first = app.shared.session.clips[app.shared.clip_index].clone();
    app.update(Action::NextClip);
    assert!(!app.shared.dirty);
    let saved = septet::clip::Clip::read(&first).unwrap();
    let keys = saved.extra["edits"]["keys"]
        .as_array()
        .map_or(0, |k| k.len());
    assert_eq!(
        keys,
        1,
        "the key was saved with {}: {}",
        first.display(),
        app.shared.status
    );
}

/// An in mark alone shows in the panel, and an out set before it says that it cleared it
/// (the in mark went in silence, and the selection with it).
#[test]
fn a_mark_alone_shows_and_a_mark_set_past_the_other_says_it_cleared_it() {
    let (_d, mut app) = demo();
    app.update(Action::Stop);
    app.shared.seek(240.0);
    app.update(Action::MarkIn);
    let (text, _) = render(&mut app, 100, 30);
    assert!(text.contains("in at 240, no out yet"), "{text}");
    app.shared.seek(120.0);
    app.update(Action::MarkOut);
    assert!(
        app.shared
            .status
            .contains("the in mark at frame 240 was on the wrong side and is cleared"),
        "{}",
        app.shared.status
    );
    let (text, _) = render(&mut app, 100, 30);
    assert!(text.contains("out at 120, no in yet"), "{text}");
}

#[test]
fn marks_are_a_selection_saved_as_marks_never_as_a_trim() {
    let (d, mut app) = demo();
    app.update(Action::Stop);
    select(&mut app, 60.0, 180.0);
    app.update(Action::SwivelPlus);
    app.update(Action::Save);
    let path = d.path().join("clips/walk.json");
    let saved = septet::clip::Clip::read(&path).unwrap();
    let edits = &saved.extra["edits"];
    assert!(edits["trim"].is_null(), "marks are not a trim: {edits}");
    assert_eq!(edits["marks"], serde_json::json!([0.5, 1.5]));
    // Exported headless, the saved clip is whole.
    let x = d.path().join("x.json");
    let said = common::ok(&common::sh(&format!(
        "export {} --out {}",
        common::p(&path),
        common::p(&x)
    )));
    assert!(said.contains("exported 343 frames"), "{said}");
    // Reopened, the marks come back as the selection.
    let app2 = app_on(d.path());
    assert_eq!(
        (app2.shared.marks.mark_in, app2.shared.marks.mark_out),
        (Some(60), Some(180))
    );
}

#[test]
fn repeated_plane_changes_over_a_range_replace_each_other() {
    let (_d, mut app) = demo();
    app.update(Action::Stop);
    select(&mut app, 60.0, 180.0);
    for a in [
        Action::CyclePlane,
        Action::CyclePlane,
        Action::SwivelPlus,
        Action::SwivelPlus,
        Action::SwivelMinus,
    ] {
        app.update(a);
    }
    let planes = &app.shared.edits().unwrap().planes;
    assert_eq!(planes.len(), 1, "one edit for one range: {planes:?}");
    assert_eq!(planes[0].plane.swivel_deg, 5.0);
    // Back to the default over the range: no edit left at all; undo walks back one press.
    app.update(Action::CyclePlane);
    app.update(Action::SwivelMinus);
    assert!(
        app.shared.edits().unwrap().planes.is_empty(),
        "{:?}",
        app.shared.edits()
    );
    app.update(Action::Undo);
    assert_eq!(app.shared.edits().unwrap().planes[0].plane.swivel_deg, 5.0);
}

#[test]
fn plane_keys_change_the_marked_range_with_the_playhead_outside_it() {
    let (_d, mut app) = demo();
    app.update(Action::Stop);
    select(&mut app, 120.0, 240.0);
    app.shared.seek(268.0);
    for a in [Action::CyclePlane, Action::SwivelPlus, Action::SwivelPlus] {
        app.update(a);
    }
    let planes = &app.shared.edits().unwrap().planes;
    assert_eq!(planes.len(), 1, "one edit for one range: {planes:?}");
    assert_eq!((planes[0].from, planes[0].to), (120, 240));
    assert_eq!(planes[0].plane.mode.name(), "pole", "{planes:?}");
    assert_eq!(planes[0].plane.swivel_deg, 10.0, "{planes:?}");
    says(&app, "pole +10°");
}

#[test]
fn a_clip_made_with_t_keeps_its_link_to_the_take() {
    let (d, mut app) = demo();
    app.update(Action::Stop);
    select(&mut app, 100.0, 250.0);
    app.update(Action::Trim);
    let made = d.path().join("clips/walk_100-250.json");
    let c = septet::clip::Clip::read(&made).unwrap();
    assert_eq!(c.extra["solve"]["first_frame"], serde_json::json!(100));
    assert!(c.extra["solve"]["source"].is_string(), "the take is named");
    let k = app
        .shared
        .session
        .clips
        .iter()
        .position(|p| *p == made)
        .unwrap();
    app.shared.open_clip(k).unwrap();
    let l = app.shared.loaded.as_ref().unwrap();
    assert_eq!(l.edited.len(), 151);
    assert_eq!(
        l.ghost.len(),
        151,
        "the sensor ghost shows: {}",
        app.shared.status
    );
    // The ghost is the take's frames 100.. : its first frame is frame 100 of the whole take.
    let before = app.shared.positions_at(75).unwrap();
    app.update(Action::SwivelPlus);
    app.update(Action::SwivelPlus);
    let after = app.shared.positions_at(75).unwrap();
    let e = septet::skeleton::Joint::LeftElbow.index();
    assert!(
        (before[e] - after[e]).length() > 0.01,
        "a plane edit on the new clip re-solves from the take"
    );
}

/// The demo's real walk looped to a clip too big to open at once (> 20 MB), written to `to`.
fn big_walk(session: &std::path::Path, to: &std::path::Path) -> septet::clip::Clip {
    let clip = septet::clip::Clip::read(&session.join("clips/walk.json")).unwrap();
    let frames: Vec<_> = clip
        .frames
        .iter()
        .cycle()
        .take(clip.frames.len() * 80)
        .copied()
        .collect();
    let mut big = septet::clip::Clip::new("long walk", clip.fps, clip.skeleton.clone(), frames);
    // Still solved from the session's walk take (longer than the take now: no ghost, but
    // the take's calibration and sensor health).
    big.extra = clip.extra.clone();
    big.write(to, false).unwrap();
    assert!(std::fs::metadata(to).unwrap().len() > 20_000_000);
    big
}

#[test]
fn a_big_clip_shows_its_first_frame_while_the_rest_opens() {
    let dir = tempfile::tempdir().unwrap();
    common::copy_dir(&septet::session::demo_dir(), dir.path());
    let walk = dir.path().join("clips/walk.json");
    let big = big_walk(dir.path(), &walk);
    let first = big.frames[0].forward(&big.skeleton).positions;

    let mut app = app_on(dir.path());
    assert!(
        app.shared.loaded.is_none(),
        "a big clip opens in the background"
    );
    let start = std::time::Instant::now();
    let mut seen_while_opening = false;
    while app.shared.loaded.is_none() {
        app.tick(1.0 / 60.0);
        if app.shared.loaded.is_none() && app.shared.positions_at(0).is_some() {
            let shown = app.shared.positions_at(app.shared.current()).unwrap();
            for (a, b) in shown.iter().zip(&first) {
                assert!((*a - *b).length() < 1e-4, "the preview shows frame 0");
            }
            render(&mut app, 100, 30);
            seen_while_opening = true;
        }
        assert!(start.elapsed().as_secs() < 60, "the clip opens");
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    assert!(
        seen_while_opening,
        "the first frame showed before the clip was open"
    );
    assert_eq!(app.shared.frame_count(), big.frames.len());
    // The take is read after the clip opened, and attached when it is done.
    assert!(
        app.shared.attaching.is_some(),
        "the walk's take is read next"
    );
    while app.shared.attaching.is_some() {
        app.tick(1.0 / 60.0);
        assert!(start.elapsed().as_secs() < 60, "the take is attached");
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let l = app.shared.loaded.as_ref().unwrap();
    assert_eq!(l.health.len(), 7, "every sensor's health from the take");
}

/// On a trimmed clip the TUI holds keys, marks and plane edits inside what the trim keeps, as
/// the command line does (a key at 0 s on a clip trimmed to 1..2 s changed its first 0.25 s);
/// a plane edit with no marks covers the kept range; K on a key says what to do instead.
#[test]
fn a_trimmed_clip_takes_no_key_mark_or_plane_edit_outside_what_it_keeps() {
    let (_d, mut app) = demo();
    app.update(Action::Stop);
    app.shared.edit(|e| e.trim = Some((120, 240)));
    app.shared.seek(30.0);
    assert_eq!(
        app.shared.current(),
        120,
        "the playhead stays inside the trim"
    );
    // Were it outside (the clip's frames as the playhead left them, say), nothing is put there.
    app.shared.frame = 30.0;
    for a in [Action::AddKey, Action::MarkIn, Action::MarkOut] {
        app.update(a);
        assert!(
            app.shared.status.contains("outside the kept range 1..2 s"),
            "{a:?}: {}",
            app.shared.status
        );
    }
    let e = app.shared.edits().unwrap();
    assert!(e.keys.is_empty() && app.shared.marks.range().is_none());
    app.update(Action::CyclePlane);
    let planes = &app.shared.edits().unwrap().planes;
    assert_eq!((planes[0].from, planes[0].to), (120, 240), "{planes:?}");
    app.shared.seek(150.0);
    app.update(Action::AddKey);
    app.update(Action::AddKey);
    says(&app, "already");
    assert_eq!(app.shared.edits().unwrap().keys.len(), 1);
}

/// X trims the clip itself to the marks as one undo step: the frames it keeps play as they
/// did, the saved clip carries the trim and exports only those frames; undo gives back the
/// state before it (the marks stay), X again keeps every frame again, and a redo of the trim
/// brings the playhead back inside it.
#[test]
fn x_trims_the_clip_to_the_marks_and_undo_or_x_again_keeps_every_frame() {
    let (d, mut app) = demo();
    app.update(Action::Stop);
    app.update(Action::TrimToMarks);
    says(&app, "marks first");
    app.shared.seek(100.0);
    app.update(Action::AddKey);
    let before: Vec<_> = (0..343)
        .map(|k| app.shared.positions_at(k).unwrap())
        .collect();
    select(&mut app, 60.0, 180.0);
    app.update(Action::TrimToMarks);
    says(&app, "trimmed to 0.5..1.5 s (121 frames kept");
    assert_eq!(app.shared.kept_range(), (60, 180));
    assert_eq!(app.shared.marks.range(), Some((60, 180)), "the marks stay");
    app.shared.seek(300.0);
    assert_eq!(
        app.shared.current(),
        180,
        "the playhead stays inside the trim"
    );
    app.update(Action::Save);
    let path = d.path().join("clips/walk.json");
    let saved = septet::clip::Clip::read(&path).unwrap();
    assert_eq!(saved.extra["edits"]["trim"], serde_json::json!([0.5, 1.5]));
    let x = d.path().join("x.json");
    let said = common::ok(&common::sh(&format!(
        "export {} --out {}",
        common::p(&path),
        common::p(&x)
    )));
    assert!(said.contains("exported 121 frames"), "{said}");
    // A trim never changes the frames it keeps (the key before it still shapes them): the
    // export holds frames 60–180 as they played untrimmed.
    let out = septet::clip::Clip::read(&x).unwrap();
    for (i, pose) in out.frames.iter().enumerate() {
        let now = pose.forward(&out.skeleton).positions;
        for (a, b) in now.iter().zip(before[60 + i].iter()) {
            assert!((*a - *b).length() < 1e-4, "frame {} moved", 60 + i);
        }
    }
    // Undo widens it again, the marks as they were; a redo narrows it once more, and a mark
    // set outside it meanwhile goes, the playhead comes back inside.
    app.update(Action::Undo);
    says(&app, "trim");
    assert_eq!(app.shared.kept_range(), (0, 342));
    assert_eq!(app.shared.marks.range(), Some((60, 180)));
    app.shared.seek(300.0);
    app.update(Action::MarkOut);
    app.update(Action::Redo);
    says(&app, "the marks outside the trim are cleared");
    assert_eq!(app.shared.kept_range(), (60, 180));
    assert_eq!(app.shared.current(), 180);
    assert_eq!(
        app.shared.marks.mark_out, None,
        "a mark outside the trim goes"
    );
    // Marks inside a trim narrow it; with the marks on the trim, X clears it.
    app.shared.seek(90.0);
    app.update(Action::MarkOut);
    app.update(Action::TrimToMarks);
    assert_eq!(app.shared.kept_range(), (60, 90));
    app.update(Action::TrimToMarks);
    says(&app, "all 343 frames are kept");
    assert_eq!(app.shared.kept_range(), (0, 342));
    app.update(Action::Undo);
    assert_eq!(app.shared.kept_range(), (60, 90));
}

/// Marks a file keeps outside its trim (a trim set by hand or with `septet edit --untrim
/// --trim`) select nothing the clip keeps: they are dropped when it is read, and the command
/// line says so when its trim leaves them out.
#[test]
fn marks_outside_the_trim_are_dropped_and_x_never_widens_the_trim() {
    let (d, mut app) = demo();
    app.update(Action::Stop);
    select(&mut app, 100.0, 160.0);
    app.update(Action::Save);
    let path = d.path().join("clips/walk.json");
    let said = common::ok(&common::sh(&format!(
        "edit {} --untrim --trim 0..0.5 --out {}",
        common::p(&path),
        common::p(&path)
    )));
    assert!(said.contains("marks lay outside the new trim"), "{said}");
    let saved = septet::clip::Clip::read(&path).unwrap();
    assert!(saved.extra["edits"]["marks"].is_null(), "{said}");
    // Written by hand outside the trim, they are not read as a selection either.
    let text = std::fs::read_to_string(&path).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["edits"]["marks"] = serde_json::json!([0.8, 1.3]);
    std::fs::write(&path, v.to_string()).unwrap();
    let mut app = app_on(d.path());
    assert_eq!(app.shared.marks.range(), None);
    assert_eq!(app.shared.kept_range(), (0, 60));
    app.update(Action::TrimToMarks);
    says(&app, "trim cleared");
}

/// A clip of marked frames that a plane edit across the marks shapes is baked, and says that
/// edit is why (it blamed keys or filters beyond the marks, with none there).
#[test]
fn a_clip_of_the_marks_says_which_edit_baked_it() {
    let (d, mut app) = demo();
    app.update(Action::Stop);
    app.update(Action::CyclePlane); // the left arm to the pole, over the whole clip
    select(&mut app, 160.0, 220.0);
    app.update(Action::Trim);
    says(
        &app,
        "(the edits baked in: a plane edit across a mark shapes these frames)",
    );
    let cut = septet::clip::Clip::read(&d.path().join("clips/walk_160-220.json")).unwrap();
    assert_eq!(cut.frames.len(), 61);
    assert!(
        cut.extra.get("solve").is_none(),
        "a baked clip is not linked"
    );
}

fn key_frames(app: &App) -> Vec<usize> {
    let keys = &app.shared.edits().unwrap().keys;
    keys.iter().map(|k| k.frame).collect()
}

/// alt-→ / alt-← move the keyframe at the playhead a frame, keeping its interpolation, and
/// take the playhead along; never onto another key, never out of the trim; undo puts it back.
#[test]
fn a_keyframe_moves_a_frame_at_a_time_and_keeps_its_interpolation() {
    let (_d, mut app) = demo();
    app.update(Action::Stop);
    app.update(Action::MoveKeyLater);
    says(&app, "no keyframe here");
    for k in [100.0, 102.0] {
        app.shared.seek(k);
        app.update(Action::AddKey);
    }
    app.shared.seek(100.0);
    app.update(Action::CycleInterp);
    let interp = app.shared.edits().unwrap().keys[0].interp;
    app.update(Action::MoveKeyLater);
    assert_eq!(app.shared.current(), 101, "{}", app.shared.status);
    assert_eq!(key_frames(&app), vec![101, 102]);
    assert_eq!(app.shared.edits().unwrap().keys[0].interp, interp);
    app.update(Action::MoveKeyLater);
    says(&app, "frame 102 has a keyframe");
    assert_eq!(app.shared.edits().unwrap().keys.len(), 2);
    app.update(Action::Undo);
    assert_eq!(key_frames(&app), vec![100, 102]);
    // At the trim's edge the key stays.
    app.shared.edit(|e| e.trim = Some((100, 200)));
    app.shared.seek(100.0);
    app.update(Action::MoveKeyEarlier);
    says(&app, "at the start");
}

/// Saves the clip the app shows, reopens the session and checks it comes back as shown: the
/// reopen re-solves every plane edit over the whole clip, so any stretch re-solved alone
/// that came out otherwise shows here (and the reopened clip says it is unsaved).
fn reopens_as_shown(d: &std::path::Path, app: &mut App) {
    let shown: Vec<_> = (0..343)
        .map(|k| app.shared.positions_at(k).unwrap())
        .collect();
    app.update(Action::Save);
    let again = app_on(d);
    assert!(
        !again.shared.dirty,
        "reopened unsaved: {}",
        again.shared.status
    );
    for (k, was) in shown.iter().enumerate() {
        let now = again.shared.positions_at(k).unwrap();
        for (a, b) in now.iter().zip(was.iter()) {
            assert!(
                (*a - *b).length() < 1e-4,
                "frame {k} moved {} m",
                (*a - *b).length()
            );
        }
    }
}

/// A continuity edit follows the frame before it: re-solving just its stretch gives what
/// re-solving the whole clip gives, so a saved clip reopens as it was shown and saved.
/// Solved cold at the stretch's start, the left hip and knee came back up to 0.98° off
/// after an arm edit over the whole clip, and the clip reopened unsaved.
#[test]
fn a_continuity_edit_after_another_reopens_as_it_was_saved() {
    let (d, mut app) = demo();
    app.update(Action::Stop);
    app.update(Action::CyclePlane); // the left arm to the pole, over the whole clip
    select(&mut app, 60.0, 120.0);
    for a in [
        Action::SelectLimb,
        Action::SelectLimb,
        Action::CyclePlane,
        Action::CyclePlane,
    ] {
        app.update(a);
    }
    says(&app, "left_leg: continuity");
    assert_eq!(app.shared.edits().unwrap().planes.len(), 2);
    reopens_as_shown(d.path(), &mut app);
}

/// An edit of one limb re-solves that limb only: another limb in continuity over the whole
/// clip keeps its frames (solved from the stretch's start cold, it would not be what the
/// whole clip's solve gave it), and the stretch is not widened to the whole clip for it.
#[test]
fn an_edit_of_one_limb_leaves_another_in_continuity_as_it_was() {
    let (d, mut app) = demo();
    app.update(Action::Stop);
    for a in [
        Action::SelectLimb,
        Action::SelectLimb,
        Action::CyclePlane,
        Action::CyclePlane,
    ] {
        app.update(a);
    }
    says(&app, "left_leg: continuity +0° on frames 0–342");
    let leg: Vec<_> = (0..343)
        .map(|k| app.shared.positions_at(k).unwrap()[Joint::LeftKnee.index()])
        .collect();
    select(&mut app, 100.0, 150.0);
    app.update(Action::SelectLimb); // the right leg
    app.update(Action::SelectLimb); // the left arm
    app.update(Action::SwivelPlus);
    says(&app, "left_arm");
    for (k, was) in leg.iter().enumerate() {
        let now = app.shared.positions_at(k).unwrap()[Joint::LeftKnee.index()];
        assert!((now - *was).length() < 1e-12, "frame {k}'s left knee moved");
    }
    reopens_as_shown(d.path(), &mut app);
}

/// Sensor ids 4 and 5 swapped in a recording (the wrists' sensors strapped the other way).
fn swap_wrist_ids(path: &std::path::Path) {
    let text = std::fs::read_to_string(path).unwrap();
    let swapped: String = text
        .lines()
        .map(|l| {
            let mut f: Vec<&str> = l.split(',').collect();
            if f.len() > 2 && !l.starts_with('#') {
                f[1] = match f[1] {
                    "4" => "5",
                    "5" => "4",
                    other => other,
                };
            }
            f.join(",") + "\n"
        })
        .collect();
    std::fs::write(path, swapped).unwrap();
}

/// A standing whose wrist sensors are swapped is refused with the two maps that fit, named
/// by their keys; the session's take (the same straps) puts the wrists' swap first, where
/// a standing alone finds the ankles' (the actor turned round) as likely. `w` takes it,
/// saves it in session.json and calibrates again with it.
#[test]
fn a_swap_found_at_calibration_is_offered_ranked_by_the_take_and_taken_with_a_key() {
    let (d, _) = demo();
    swap_wrist_ids(&d.path().join("standing.csv"));
    swap_wrist_ids(&d.path().join("takes/walk.csv"));
    std::fs::remove_file(d.path().join("calib.json")).unwrap();
    let mut app = app_on(d.path());
    app.screen = Screen::Calibrate;
    app.update(Action::Confirm);
    assert!(app.shared.session.calibration.is_none());
    says(&app, "w or W takes");
    let (shown, _) = render(&mut app, 120, 40);
    assert!(shown.contains("the sensors look swapped"), "{shown}");
    let flat = shown.split_whitespace().collect::<Vec<_>>().join(" ");
    for words in [
        "w: sensor 5 on the left wrist, sensor 4 on the right wrist",
        "W: sensor 7 on the left ankle, sensor 6 on the right ankle",
        "the take fits w's map",
    ] {
        assert!(flat.contains(words), "{words:?} not in {shown}");
    }
    assert!(
        !shown.contains("--sensors"),
        "the TUI names keys, not flags: {shown}"
    );
    app.update(Action::TakeSwap);
    let calibration = app.shared.session.calibration.as_ref();
    assert!(calibration.is_some(), "{}", app.shared.status);
    assert!(
        calibration.unwrap().device_tilt_deg() < 1.0,
        "the right map finds the level transmitter: {}",
        app.shared.status
    );
    says(&app, "saved in session.json");
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("session.json")).unwrap())
            .unwrap();
    assert!(
        meta["sensors"]
            .as_str()
            .unwrap()
            .contains("left_wrist=5,right_wrist=4"),
        "{meta}"
    );
    assert!(d.path().join("calib.json").exists());
}

/// A calib.json that cannot be read is named as bad on the Calibrate screen, with why, and not
/// as missing ("this session has no calibration yet" sent the operator looking for a file
/// that was there).
#[test]
fn an_unreadable_calibration_is_called_unreadable_not_missing() {
    let (d, _) = demo();
    let calib = d.path().join("calib.json");
    let text = std::fs::read(&calib).unwrap();
    std::fs::write(&calib, &text[..1500]).unwrap();
    let mut app = app_on(d.path());
    app.screen = Screen::Calibrate;
    let (shown, _) = render(&mut app, 100, 30);
    assert!(
        shown.contains("calib.json is there but cannot be read"),
        "{shown}"
    );
    assert!(shown.contains("not valid JSON"), "{shown}");
    assert!(!shown.contains("no calibration yet"), "{shown}");
}

/// Quitting with "save" where the clip cannot be saved in place (a read-only session, a full
/// disk) keeps the edits in a file of their own elsewhere and names it once the terminal is
/// back; the prompt kept asking, and only "quit without saving" let the operator out.
#[test]
fn save_and_quit_where_saving_fails_keeps_the_edits_elsewhere() {
    use ratatui::crossterm::event::KeyCode;
    let (_d, mut app) = demo_with_a_key_it_cannot_save();
    app.update(Action::Quit);
    assert!(app.prompt.is_some(), "unsaved edits ask first");
    app.key(&key(KeyCode::Char('y')));
    assert!(app.quit, "{}", app.shared.status);
    let words = app.shared.farewell.clone().expect("where the edits went");
    assert!(words.contains("edits NOT saved in place"), "{words}");
    assert!(app.shared.farewell_failed, "the exit status says it too");
    let kept = words.rsplit("kept instead in ").next().unwrap();
    let back = septet::clip::Clip::read(std::path::Path::new(kept)).unwrap();
    let _ = std::fs::remove_file(kept);
    assert_eq!(back.extra["edits"]["keys"].as_array().unwrap().len(), 1);
}

/// At 80×24 with a device (its string wraps) the Calibrate panel shows whole lines only:
/// what does not fit is left out, not cut mid-sentence (the posture's last sentence was).
#[test]
fn the_calibrate_panel_at_80_by_24_leaves_out_what_does_not_fit() {
    let (_d, mut app) = demo();
    app.shared.device = Some("flock:/dev/pts/5@230400,birds=7,ert,hemisphere=-x".into());
    app.screen = Screen::Calibrate;
    let (shown, _) = render(&mut app, 80, 24);
    let flat = shown
        .lines()
        .map(|l| l.split('│').nth(1).unwrap_or("").trim())
        .collect::<Vec<_>>()
        .join(" ");
    assert!(flat.contains("ankles 6 7 (left, right)"), "{shown}");
    assert!(flat.contains("device frame: heading"), "{shown}");
    assert_eq!(
        flat.contains("The actor stands upright"),
        flat.contains("puts it next to."),
        "the posture's words whole or not at all: {shown}"
    );
    let (wide, _) = render(&mut app, 120, 40);
    assert!(wide.contains("puts it next to."), "{wide}");
}

/// At 80×24 the Record panel's device string wraps between its parts, never inside one: a
/// string with no spaces was cut mid-word ("…/flock-of-bir" / "ds@230400").
#[test]
fn the_record_panel_at_80_by_24_wraps_the_device_between_its_parts() {
    let (_d, mut app) = demo();
    let device = "flock:/tmp/capture-pc/trackers/flock-of-birds@230400,birds=7,ert,hemisphere=-x";
    app.shared.device = Some(device.into());
    app.screen = Screen::Record;
    let (shown, _) = render(&mut app, 80, 24);
    let panel: Vec<&str> = shown
        .lines()
        .filter_map(|l| l.split('│').nth(1).map(str::trim))
        .collect();
    let first = panel
        .iter()
        .position(|l| l.starts_with("device "))
        .unwrap_or_else(|| panic!("{shown}"));
    let wrapped = &panel[first..first + 3];
    assert_eq!(wrapped.concat(), format!("device {device}"), "{shown}");
    for part in ["flock-of-birds@", "hemisphere=-x"] {
        assert!(wrapped.iter().any(|l| l.contains(part)), "{part}: {shown}");
    }
}

/// Ticks until the open clip's take is read and attached (or none is being read).
fn wait_for_take(app: &mut App) {
    tick_while(app, 60, |app| {
        app.shared.loading.is_some() || app.shared.attaching.is_some()
    });
}

/// A plane edit made while calib.json cannot be read re-solves with the calibration the clip
/// carries; a clip that carries none says that is why it is not re-solved (it blamed a
/// missing take), and it is re-solved once the session opens with a calibration that reads:
/// the clip's frames then carry it, as an export writes them.
#[test]
fn a_plane_edit_made_without_a_readable_calibration_is_said_and_applied_later() {
    let (d, _) = demo();
    let calib = d.path().join("calib.json");
    let good = std::fs::read(&calib).unwrap();
    std::fs::write(&calib, &good[..good.len() / 3]).unwrap();
    let mut app = app_on(d.path());
    wait_for_take(&mut app);
    app.update(Action::Stop);
    let before = app.shared.positions_at(100).unwrap();
    app.update(Action::CyclePlane);
    let moved = before
        .iter()
        .zip(&app.shared.positions_at(100).unwrap())
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0, f64::max);
    assert!(
        moved > 1e-3,
        "re-solved with the clip's own calibration: {}",
        app.shared.status
    );
    // A clip that carries no calibration of its own.
    let clip = d.path().join("clips/walk.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&clip).unwrap()).unwrap();
    v["solve"]
        .as_object_mut()
        .unwrap()
        .remove("calibration_used");
    std::fs::write(&clip, v.to_string()).unwrap();
    let mut app = app_on(d.path());
    wait_for_take(&mut app);
    app.update(Action::Stop);
    let before = app.shared.positions_at(100).unwrap();
    app.update(Action::CyclePlane);
    says(&app, "calib.json");
    app.update(Action::Save);
    std::fs::write(&calib, &good).unwrap();
    let mut app = app_on(d.path());
    wait_for_take(&mut app);
    let after = app.shared.positions_at(100).unwrap();
    let moved = before
        .iter()
        .zip(&after)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0, f64::max);
    assert!(
        moved > 1e-3,
        "the plane edit is applied once the take can be read ({moved} m)"
    );
    // The file's frames did not carry it: unsaved until saved, and said.
    assert!(app.shared.dirty);
    says(&app, "re-solved now");
    app.update(Action::Save);
    let mut app = app_on(d.path());
    wait_for_take(&mut app);
    assert!(!app.shared.dirty, "saved, the frames carry the plane edit");
    let again = app.shared.positions_at(100).unwrap();
    assert!((again[0] - after[0]).length() < 1e-9);
}

/// A solve of `take` into `clip` started as the TUI starts one when a take closes.
fn start_solve(app: &mut App, take: std::path::PathBuf, clip: std::path::PathBuf, saved: &str) {
    let cal = app.shared.session.calibration.clone().unwrap();
    app.shared.solving = Some(septet::tui::solve_job::SolveJob::start(
        take,
        clip,
        cal,
        saved.into(),
    ));
}

/// Ticks while `busy` holds (at most `secs` seconds).
fn tick_while(app: &mut App, secs: u64, busy: impl Fn(&App) -> bool) {
    let start = std::time::Instant::now();
    while busy(app) {
        app.tick(1.0 / 60.0);
        assert!(start.elapsed().as_secs() < secs, "{}", app.shared.status);
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
}

/// `q` while a take just recorded is being solved asks first (it quit at once and left the
/// take without its clip, which nothing in the TUI makes later); `y` quits once the clip is
/// written and says what became of it. A signal meanwhile says the take is not solved, and
/// how to solve it (it said "solving it into …" and exited).
#[test]
fn quitting_while_a_take_is_solved_waits_for_its_clip_or_says_how_to_make_it() {
    use ratatui::crossterm::event::KeyCode;
    let (d, mut app) = demo();
    start_solve(
        &mut app,
        d.path().join("takes/walk.csv"),
        d.path().join("clips/w1.json"),
        "take saved: takes/walk.csv (343 frames, 0 gaps)",
    );
    app.update(Action::Quit);
    assert!(!app.quit, "asked first");
    says(&app, "being solved");
    app.key(&key(KeyCode::Char('y')));
    tick_while(&mut app, 60, |app| !app.quit);
    assert!(d.path().join("clips/w1.json").is_file());
    let words = app.shared.farewell.clone().unwrap_or_default();
    assert!(words.contains("opened as clips/w1.json"), "{words}");
    // A take that is not there: the job ends at once and writes nothing after the test.
    let (other, mut app) = demo();
    start_solve(
        &mut app,
        other.path().join("takes/none.csv"),
        other.path().join("clips/none.json"),
        "take saved: takes/none.csv (343 frames, 0 gaps)",
    );
    app.shared.stop_for_signal();
    let said = app.shared.status.clone();
    assert!(
        said.contains("not solved") && said.contains("septet solve --raw"),
        "{said}"
    );
    // A solve that fails while the quit waits for it: the app stays and says so (it quit
    // with only the failure said).
    let (other, mut app) = demo();
    start_solve(
        &mut app,
        other.path().join("takes/none.csv"),
        other.path().join("clips/none.json"),
        "take saved: takes/none.csv",
    );
    app.update(Action::Quit);
    app.key(&key(KeyCode::Char('y')));
    tick_while(&mut app, 30, |app| {
        app.shared.solving.is_some() || app.shared.status.contains("quitting once")
    });
    assert!(!app.quit, "{}", app.shared.status);
    says(&app, "solving it failed");
    says(&app, "not quitting");
}

/// A standing captured from a device that cannot be opened says why and stops: it waited
/// for ever on "waiting for the first samples…".
#[test]
fn a_calibration_from_a_device_that_cannot_be_opened_says_why() {
    let (d, mut app) = demo();
    let missing = d.path().join("no-such.pty");
    app.shared.device = Some(format!("flock:{}@115200,birds=7", missing.display()));
    app.update(Action::ScreenCalibrate);
    app.update(Action::Confirm);
    tick_while(&mut app, 30, |app| {
        !app.shared.status.contains("nothing was calibrated")
    });
    says(&app, "cannot open");
    assert!(app.shared.recording.is_none());
}

/// A take recorded before the session had a calibration gets its clip once one is saved:
/// the TUI listed it under Takes but had no way to solve it.
#[test]
fn a_take_without_a_clip_is_solved_once_a_calibration_is_saved() {
    let (d, _) = demo();
    std::fs::copy(
        d.path().join("takes/walk.csv"),
        d.path().join("takes/later.csv"),
    )
    .unwrap();
    let mut app = app_on(d.path());
    wait_for_take(&mut app);
    app.update(Action::ScreenCalibrate);
    app.update(Action::Confirm);
    says(&app, "takes/later.csv had no clip");
    tick_while(&mut app, 60, |app| app.shared.solving.is_some());
    app.tick(1.0 / 60.0);
    assert!(
        d.path().join("clips/later.json").is_file(),
        "{}",
        app.shared.status
    );
    says(&app, "opened as clips/later.json");
    // Every take has its clip now: a calibration saved again solves nothing.
    app.update(Action::ScreenCalibrate);
    app.update(Action::Confirm);
    assert!(app.shared.solving.is_none(), "{}", app.shared.status);
}

/// A take solved in the TUI whose recorded sensor map is not the calibration's says so, as
/// `septet solve` does (the TUI's solve said nothing of it).
#[test]
fn a_take_recorded_with_another_map_is_warned_of_when_solved_in_the_tui() {
    let (d, mut app) = demo();
    let take = d.path().join("takes/swapped");
    std::fs::create_dir_all(&take).unwrap();
    std::fs::copy(d.path().join("takes/walk.csv"), take.join("samples.csv")).unwrap();
    std::fs::write(take.join("raw.bin"), b"").unwrap();
    std::fs::write(
        take.join("header.json"),
        r#"{"format": "septet-take", "version": 1, "device": "sim", "sensor_map": {"ids": [1, 2, 3, 5, 4, 6, 7], "mounts": ["proximal", "proximal", "proximal", "proximal", "proximal", "proximal", "proximal"]}}"#,
    )
    .unwrap();
    start_solve(
        &mut app,
        take,
        d.path().join("clips/swapped.json"),
        "take saved: takes/swapped",
    );
    tick_while(&mut app, 60, |app| app.shared.solving.is_some());
    says(&app, "was recorded with the sensor map");
}

/// Keys that need a clip say so when none is open (K, ctrl-s and T did nothing at all).
#[test]
fn keys_that_need_a_clip_say_so_when_none_is_open() {
    let d = tempfile::tempdir().unwrap();
    let mut app = app_on(d.path());
    for (action, what) in [
        (Action::AddKey, "keyframes"),
        (Action::Save, "nothing to save"),
        (Action::Trim, "a clip of the marked frames"),
        (Action::CyclePlane, "a plane edit"),
    ] {
        app.shared.status.clear();
        app.update(Action::ScreenEdit);
        app.update(action);
        assert!(
            app.shared.status.starts_with(what) && app.shared.status.contains("no clip is open"),
            "{action:?}: {}",
            app.shared.status
        );
    }
}
