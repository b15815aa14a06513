//! File formats: parsers and writers with no maths beyond what the format needs.
pub mod bvh;
pub mod bvh_clip;
pub mod bvh_map;
pub mod json;
pub mod mocap_csv;
pub mod number;
pub mod toml_words;
