//! `WindowGrid`: the 6 × 8 non-overlapping windows a frame is split into (paper, section 3.2.1).

/// Rows of windows in every frame (paper, section 3.2.1: "6 vertical").
pub const GRID_ROWS: usize = 6;
/// Columns of windows in every frame (paper, section 3.2.1: "8 horizontal").
pub const GRID_COLS: usize = 8;
/// Windows per frame.
pub const WINDOWS: usize = GRID_ROWS * GRID_COLS;

/// The windows of a `width × height` image: `GRID_ROWS × GRID_COLS` rectangles of
/// `width / GRID_COLS × height / GRID_ROWS` pixels (integer division), starting at the
/// top-left corner. The pixels left over on the right and at the bottom belong to no
/// window. A 320 × 240 frame gives 40 × 40-pixel windows and no leftovers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WindowGrid {
    /// Image width, pixels.
    pub width: usize,
    /// Image height, pixels.
    pub height: usize,
    /// Window width, pixels.
    pub window_width: usize,
    /// Window height, pixels.
    pub window_height: usize,
}

impl WindowGrid {
    /// The grid of a `width × height` image.
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            window_width: width / GRID_COLS,
            window_height: height / GRID_ROWS,
        }
    }

    /// Pixels per window.
    pub fn window_pixels(&self) -> usize {
        self.window_width * self.window_height
    }

    /// Index of the window in row `row` (from the top) and column `col` (from the left):
    /// row-major, `row * GRID_COLS + col`.
    pub fn index(row: usize, col: usize) -> usize {
        row * GRID_COLS + col
    }

    /// Window row of image row `y`, or `None` for the leftover rows at the bottom.
    pub fn row_of(&self, y: usize) -> Option<usize> {
        if self.window_height == 0 {
            return None;
        }
        let r = y / self.window_height;
        (r < GRID_ROWS).then_some(r)
    }

    /// Sums `values` (one image row) over each window's columns into `out[col]`, adding
    /// to what is there. Values past the last window are ignored.
    pub fn add_row_sums(&self, values: &[f32], out: &mut [f32; GRID_COLS]) {
        if self.window_width == 0 {
            return;
        }
        for (chunk, o) in values.chunks_exact(self.window_width).zip(out.iter_mut()) {
            *o += sum(chunk);
        }
    }
}

/// The sum of `values`, in eight interleaved partial sums: independent additions that
/// vectorise, where a plain running sum waits on each addition in turn.
fn sum(values: &[f32]) -> f32 {
    let mut lanes = [0.0f32; 8];
    let mut chunks = values.chunks_exact(8);
    for chunk in &mut chunks {
        for (l, v) in lanes.iter_mut().zip(chunk) {
            *l += v;
        }
    }
    lanes.iter().sum::<f32>() + chunks.remainder().iter().sum::<f32>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_frame_has_forty_pixel_square_windows() {
        let g = WindowGrid::new(320, 240);
        assert_eq!((g.window_width, g.window_height), (40, 40));
        assert_eq!(g.row_of(239), Some(5));
    }

    #[test]
    fn leftover_pixels_belong_to_no_window() {
        let g = WindowGrid::new(100, 50);
        assert_eq!((g.window_width, g.window_height), (12, 8));
        assert_eq!(g.row_of(47), Some(5));
        assert_eq!(g.row_of(48), None);
        let mut sums = [0.0; GRID_COLS];
        g.add_row_sums(&[1.0; 100], &mut sums);
        assert_eq!(sums, [12.0; GRID_COLS]);
    }
}
