//! Pieces more than one screen draws: the figure, the timeline, the hint bar, the help
//! overlay and the quit prompt.

pub mod graphics;
pub mod help;
pub mod hints;
pub mod prompt;
pub mod scene;
pub mod timeline;
