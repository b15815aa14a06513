//! The terminal user interface.
use crate::error::Result;
use std::path::PathBuf;

pub fn run(_session: Option<PathBuf>, _theme: Option<String>) -> Result<()> {
    Err(crate::error::Error::failed("the TUI is not built yet"))
}
