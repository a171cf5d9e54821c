//! Where each value sits in a frame's feature vector (the table is in the `features`
//! module's docs).

use super::flow::FLOW_FEATURES;
use super::grid::{GRID_COLS, WINDOWS};
use super::hough::HOUGH_FEATURES;
use super::laws::LAWS_FEATURES;
use super::structure_tensor::ORIENTATION_BINS;

/// Offset of the Hough values in a window's block.
pub const HOUGH_OFFSET: usize = 0;
/// Offset of the Laws values in a window's block.
pub const LAWS_OFFSET: usize = HOUGH_OFFSET + HOUGH_FEATURES;
/// Offset of the structure-tensor histogram in a window's block.
pub const STRUCTURE_OFFSET: usize = LAWS_OFFSET + LAWS_FEATURES;
/// Offset of the optical-flow values in a window's block.
pub const FLOW_OFFSET: usize = STRUCTURE_OFFSET + ORIENTATION_BINS;
/// Values per window (57).
pub const FEATURES_PER_WINDOW: usize = FLOW_OFFSET + FLOW_FEATURES;
/// Values per frame (2,736).
pub const FEATURES_PER_FRAME: usize = WINDOWS * FEATURES_PER_WINDOW;

/// Index in the frame's vector of value `offset` (0–56) of window `(row, col)`.
pub fn feature_index(row: usize, col: usize, offset: usize) -> usize {
    (row * GRID_COLS + col) * FEATURES_PER_WINDOW + offset
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_counts() {
        assert_eq!(FEATURES_PER_WINDOW, 57);
        assert_eq!(FEATURES_PER_FRAME, 2736);
        assert_eq!((LAWS_OFFSET, STRUCTURE_OFFSET, FLOW_OFFSET), (30, 39, 54));
        assert_eq!(feature_index(5, 7, 56), FEATURES_PER_FRAME - 1);
    }
}
