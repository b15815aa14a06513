//! Drawing: the stick figure rasterised with tiny-skia, and the raster shown in terminal cells.
pub mod camera;
pub mod cells;
pub mod figure;
