//! The linear controller's hand-made features (paper, section 3.2.1): a Hough transform,
//! Laws texture masks, a structure-tensor orientation histogram and optical flow, for
//! each of 6 × 8 windows of the frame; 57 values per window, 2,736 per frame
//! (`FeatureExtractor`).
//!
//! The vector holds the 48 windows in row-major order (top-left first, then along the
//! top row), and each window's 57 values in this order:
//!
//! | offset | count | feature                                                              |
//! |--------|-------|----------------------------------------------------------------------|
//! | 0–29   | 30    | Hough, per angle `k · 12°`, `k = 0..15`: largest, then second largest |
//! | 30–38  | 9     | Laws energy: L5E5, L5S5, L5R5, E5E5, E5S5, E5R5, S5S5, S5R5, R5R5      |
//! | 39–53  | 15    | structure-tensor coherency in orientation bins centred on `k · 12°`   |
//! | 54–56  | 3     | optical-flow magnitude: max, min, mean (frame pixels)                |
//!
//! Value `i` of window `(row, col)` is at `(row · 8 + col) · 57 + offset + i`
//! (`feature_index`). Angles are counter-clockwise from the image's +x axis with y up, and
//! the Hough angle and the orientation bin of the same `k` answer to the same lines.

mod extractor;
mod flow;
mod grid;
mod hough;
mod laws;
mod layout;
mod plane;
mod structure_tensor;

pub use extractor::FeatureExtractor;
pub use flow::{FLOW_FEATURES, FlowParams};
pub use grid::{GRID_COLS, GRID_ROWS, WINDOWS, WindowGrid};
pub use hough::{HOUGH_ANGLES, HOUGH_FEATURES, HOUGH_PEAKS, HOUGH_ROWS_AVERAGED, hough_angle_deg};
pub use laws::{LAWS_FEATURES, LAWS_MASKS};
pub use layout::{
    FEATURES_PER_FRAME, FEATURES_PER_WINDOW, FLOW_OFFSET, HOUGH_OFFSET, LAWS_OFFSET,
    STRUCTURE_OFFSET, feature_index,
};
pub use structure_tensor::ORIENTATION_BINS;
