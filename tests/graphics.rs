//! The figure as a picture: what septet sends a sixel or iTerm2 terminal decodes back (with a
//! third-party sixel decoder, and PNG for iTerm2) to the raster septet drew — the right size
//! for the cells it covers, the theme's background, the bones in their colours.

mod common;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui_image::picker::{Picker, ProtocolType};
use septet::render::cells::ColorDepth;
use septet::tui::action::Action;
use septet::tui::app::App;
use septet::tui::theme::Theme;
use septet::tui::widgets::graphics::Graphics;
use septet::tui::widgets::scene::Canvas;

fn app_with(protocol: ProtocolType) -> (tempfile::TempDir, App) {
    let (dir, mut app) = common::demo_app(ColorDepth::TrueColor);
    app.update(Action::Stop);
    app.shared.seek(100.0);
    // A terminal that answered: this protocol, cells of 10×20 pixels.
    let mut picker = Picker::halfblocks();
    picker.set_protocol_type(protocol);
    app.edit.graphics = Graphics::with(picker);
    (dir, app)
}

/// The escape sequence the preview's first cell carries, and the preview's size in cells.
fn sent(app: &mut App) -> (String, (u16, u16)) {
    let mut term = Terminal::new(TestBackend::new(100, 30)).unwrap();
    let mut canvas = Canvas::default();
    term.draw(|f| septet::tui::ui::draw(f, app, &mut canvas))
        .unwrap();
    let r = app.shared.hit.preview;
    let cell = &term.backend().buffer()[(r.x, r.y)];
    (cell.symbol().to_string(), (r.width, r.height))
}

/// Pixels (RGBA) near a colour.
fn near(pixels: &[u8], rgb: [u8; 3]) -> usize {
    pixels
        .chunks(4)
        .filter(|p| (0..3).all(|i| (p[i] as i32 - rgb[i] as i32).abs() <= 24))
        .count()
}

#[test]
fn a_sixel_picture_decodes_back_to_the_figure() {
    let (_d, mut app) = app_with(ProtocolType::Sixel);
    let (seq, (w, h)) = sent(&mut app);
    let start = seq.find("\x1bP").expect("a sixel DCS sequence is sent");
    let img = icy_sixel::SixelImage::decode(&seq.as_bytes()[start..]).expect("it decodes");
    // One cell is 10×20 pixels; sixel rows come in bands of six, so the height rounds up.
    assert_eq!(img.width, w as usize * 10);
    assert!(
        (0..6).contains(&(img.height - h as usize * 20)),
        "{} rows",
        img.height
    );
    let fig = Theme::dark().figure;
    let total = img.width * img.height;
    assert!(
        near(&img.pixels, fig.background) > total / 2,
        "mostly background"
    );
    assert!(
        near(&img.pixels, fig.left) > 200,
        "the left limbs in their colour"
    );
    assert!(
        near(&img.pixels, fig.right) > 200,
        "the right limbs in theirs"
    );
}

#[test]
fn an_iterm2_picture_is_the_png_of_the_figure() {
    use base64::Engine;
    let (_d, mut app) = app_with(ProtocolType::Iterm2);
    let (seq, (w, h)) = sent(&mut app);
    let body = seq
        .split("inline=1")
        .nth(1)
        .and_then(|r| r.split(':').nth(1))
        .expect("an iTerm2 inline image");
    let data: String = body
        .chars()
        .take_while(|c| *c != '\x07' && *c != '\x1b')
        .collect();
    let png = base64::engine::general_purpose::STANDARD
        .decode(data)
        .expect("base64");
    let img = image::load_from_memory(&png).expect("a PNG").to_rgba8();
    assert_eq!((img.width(), img.height()), (w as u32 * 10, h as u32 * 20));
    assert!(near(img.as_raw(), Theme::dark().figure.left) > 200);
}

#[test]
fn half_blocks_where_the_terminal_shows_no_pictures_and_h_switches() {
    let (_d, mut app) = app_with(ProtocolType::Halfblocks);
    let (seq, _) = sent(&mut app);
    assert!(
        !seq.contains('\x1b'),
        "no escape sequence in a cell: {seq:?}"
    );
    let (_d, mut app) = app_with(ProtocolType::Sixel);
    app.update(Action::HiRes);
    assert!(
        app.shared
            .status
            .contains("sixel picture of the figure off"),
        "{}",
        app.shared.status
    );
    let (seq, _) = sent(&mut app);
    assert!(!seq.contains("\x1bP"), "switched off: half blocks");
}
