//! The TUI's cost: the Edit screen of the demo session drawn into a 120×40 TestBackend
//! (layout, widgets, the tiny-skia raster and the half-block copy) frame after frame while
//! playing, and the CPU share that makes at 60 fps. The real terminal's diff-and-write on top
//! of this is small (only changed cells are sent).

use crate::error::{Error, Result};
use crate::render::cells::ColorDepth;
use crate::session::{Session, demo_dir};
use crate::tui::app::App;
use crate::tui::keymap::KeyMap;
use crate::tui::theme::Theme;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use std::time::Instant;

/// The app on the session in `dir`, as `septet DIR` opens it, with a 120×40 TestBackend and a
/// canvas to draw it into.
fn open(
    dir: &std::path::Path,
) -> Result<(
    App,
    Terminal<TestBackend>,
    crate::tui::widgets::scene::Canvas,
)> {
    let session = Session::open(dir)?;
    let app = App::new(
        session,
        KeyMap::default(),
        Theme::dark(),
        ColorDepth::TrueColor,
    );
    let term =
        Terminal::new(TestBackend::new(120, 40)).map_err(|e| Error::failed(e.to_string()))?;
    Ok((app, term, crate::tui::widgets::scene::Canvas::default()))
}

pub fn run(out: &mut dyn std::io::Write) -> Result<()> {
    let (mut app, mut term, mut canvas) = open(&demo_dir())?;
    let frames = 1200;
    let mut times = Vec::with_capacity(frames);
    let start = Instant::now();
    for _ in 0..frames {
        let t = Instant::now();
        app.tick(1.0 / 60.0);
        term.draw(|f| crate::tui::ui::draw(f, &mut app, &mut canvas))
            .map_err(|e| Error::failed(e.to_string()))?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let total = start.elapsed().as_secs_f64();
    times.sort_by(f64::total_cmp);
    let p = |q: f64| times[((times.len() - 1) as f64 * q) as usize];
    let _ = writeln!(
        out,
        "120×40 Edit screen, {frames} frames: {:.3} ms mean, p50 {:.3} ms, p99 {:.3} ms a frame (incl. raster); at 60 fps that is {:.1} % of one core",
        total / frames as f64 * 1e3,
        p(0.5),
        p(0.99),
        total / frames as f64 * 60.0 * 100.0
    );
    Ok(())
}

/// The TUI opening the session in `dir` as `septet DIR` does, drawn into a 120×40 TestBackend
/// until its first clip is open with its take: seconds until the preview first shows the
/// clip's figure, until the clip is open for editing, and until its take is attached.
pub fn first_frame(dir: &std::path::Path) -> Result<(f64, f64, f64)> {
    let start = Instant::now();
    let (mut app, mut term, mut canvas) = open(dir)?;
    let (mut figure, mut editable) = (None, None);
    loop {
        app.tick(1.0 / 60.0);
        let shows = app.shared.positions_at(app.shared.current()).is_some();
        term.draw(|f| crate::tui::ui::draw(f, &mut app, &mut canvas))
            .map_err(|e| Error::failed(e.to_string()))?;
        let now = start.elapsed().as_secs_f64();
        if shows && figure.is_none() {
            figure = Some(now);
        }
        if app.shared.loaded.is_some() && editable.is_none() {
            editable = Some(now);
        }
        if editable.is_some() && app.shared.attaching.is_none() {
            break;
        }
        if app.shared.loading.is_none() && app.shared.loaded.is_none() {
            return Err(Error::failed(format!(
                "the clip did not open: {}",
                app.shared.status
            )));
        }
        if start.elapsed().as_secs() > 300 {
            return Err(Error::failed("the clip did not open in 5 minutes"));
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let whole = start.elapsed().as_secs_f64();
    Ok((figure.unwrap_or(whole), editable.unwrap_or(whole), whole))
}
