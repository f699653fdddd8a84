//! The application's results: sweeps of runs, the paper's tables and figures from them.
//!
//! * [`sweep`] — a grid of `train` runs on disk, resumable;
//! * [`report`] — the paper's Tables 1–4, learning curves, Fig. 4 and an index from a sweep;
//! * [`plot`] — line charts and image grids as PNG;
//! * [`picture`] — pictures of grasps (the paper's Fig. 4 tiles, `render`).

pub mod picture;
pub mod plot;
pub mod report;
pub mod sweep;
