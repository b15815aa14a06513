//! The stick figure in terminal cells: a scene rasterised with tiny-skia into a pixmap of
//! two pixels per cell (kept between frames) and shown with half blocks.

use crate::render::camera::Camera;
use crate::render::cells::ColorDepth;
use crate::render::cells::blit;
use crate::render::figure::{FigureColours, Scene, draw as draw_figure};
use ratatui::Frame;
use ratatui::layout::Rect;

/// The pixmap a screen's figure is drawn into, reused while the area keeps its size.
#[derive(Default)]
pub struct Canvas {
    pixmap: Option<tiny_skia::Pixmap>,
}

impl Canvas {
    /// Draws `scene` as `cam` sees it into `area`.
    pub fn draw(
        &mut self,
        f: &mut Frame,
        area: Rect,
        cam: &Camera,
        scene: &Scene,
        colours: &FigureColours,
        depth: ColorDepth,
    ) {
        if area.width < 4 || area.height < 2 {
            return;
        }
        let (w, h) = (area.width as u32, area.height as u32 * 2);
        if self
            .pixmap
            .as_ref()
            .is_none_or(|p| p.width() != w || p.height() != h)
        {
            self.pixmap = tiny_skia::Pixmap::new(w, h);
        }
        let Some(pm) = self.pixmap.as_mut() else {
            return;
        };
        draw_figure(pm, cam, scene, colours);
        blit(pm, area, f.buffer_mut(), depth);
    }
}

/// A camera looking at `root` (x, z), at the figure's middle height.
pub fn following(mut cam: Camera, root: glam::DVec3) -> Camera {
    cam.target = glam::DVec3::new(root.x, 0.9, root.z);
    cam
}
