//! Laws texture energy of each window: nine 5 × 5 masks on the Y channel, mean absolute
//! response (paper, section 3.2.1, feature 2).
//!
//! A mask `AB` is the outer product of the vertical 1-D vector `A` and the horizontal
//! vector `B` (`L5E5` smooths vertically and differentiates horizontally, so it answers to
//! vertical edges). Each mask is applied as two 1-D convolutions over the whole Y image
//! (borders replicated), the horizontal one first, and the absolute response is averaged
//! over each window.

use super::grid::{GRID_COLS, GRID_ROWS, WindowGrid};
use super::plane::{Kernel5, Plane, convolve_rows};

/// Laws values per window.
pub const LAWS_FEATURES: usize = 9;

/// The masks, in feature order (paper, section 3.2.1).
pub const LAWS_MASKS: [&str; LAWS_FEATURES] = [
    "L5E5", "L5S5", "L5R5", "E5E5", "E5S5", "E5R5", "S5S5", "S5R5", "R5R5",
];

/// Edge, the horizontal vector of the L5E5, E5E5 masks.
const E5: Kernel5 = [-1.0, -2.0, 0.0, 2.0, 1.0];
/// Spot, the horizontal vector of the L5S5, E5S5, S5S5 masks.
const S5: Kernel5 = [-1.0, 0.0, 2.0, 0.0, -1.0];
/// Ripple, the horizontal vector of the L5R5, E5R5, S5R5, R5R5 masks.
const R5: Kernel5 = [1.0, -4.0, 6.0, -4.0, 1.0];

/// For each horizontal vector (E5, S5, R5): the feature index of each mask with vertical
/// vector L5, E5, S5, R5 in turn (the vertical vectors it is used with come first).
const MASKS: [(Kernel5, &[usize]); 3] = [(E5, &[0, 3]), (S5, &[1, 4, 6]), (R5, &[2, 5, 7, 8])];

/// Scratch: the three horizontally filtered images and one output row per vertical vector.
#[derive(Debug, Clone, Default)]
pub(crate) struct Laws {
    horizontal: [Plane; 3],
    rows: [Vec<f32>; 4],
}

impl Laws {
    /// The 9 texture energies of every window of `y` (the Y channel, 0–1).
    pub fn compute(
        &mut self,
        y: &Plane,
        grid: &WindowGrid,
        out: &mut [[f32; LAWS_FEATURES]; GRID_ROWS * GRID_COLS],
    ) {
        out.iter_mut().for_each(|o| o.fill(0.0));
        if grid.window_pixels() == 0 {
            return;
        }
        for (h, (k, _)) in self.horizontal.iter_mut().zip(&MASKS) {
            convolve_rows(y, k, h);
        }
        self.rows.iter_mut().for_each(|r| r.resize(y.width, 0.0));
        for yy in 0..y.height {
            let Some(r) = grid.row_of(yy) else { break };
            for (h, (_, features)) in self.horizontal.iter().zip(&MASKS) {
                vertical_responses(h, yy, &mut self.rows[..features.len()]);
                for (row, &m) in self.rows.iter_mut().zip(*features) {
                    row.iter_mut().for_each(|v| *v = v.abs());
                    let mut sums = [0.0; GRID_COLS];
                    grid.add_row_sums(row, &mut sums);
                    for (c, s) in sums.iter().enumerate() {
                        out[WindowGrid::index(r, c)][m] += s;
                    }
                }
            }
        }
        let scale = 1.0 / grid.window_pixels() as f32;
        out.iter_mut().flatten().for_each(|v| *v *= scale);
    }
}

/// Row `y` of `src` filtered vertically by L5, E5, S5, R5 into `rows[0..]` (as many as
/// `rows` holds). All four come from the sums and differences of the rows on either side:
/// with `p_i = a_{+i} + a_{−i}` and `m_i = a_{+i} − a_{−i}`, L5 is `p₂ + 4p₁ + 6a₀`, E5 is
/// `m₂ + 2m₁`, S5 is `2a₀ − p₂` and R5 is `p₂ − 4p₁ + 6a₀`.
fn vertical_responses(src: &Plane, y: usize, rows: &mut [Vec<f32>]) {
    let y = y as isize;
    let [a, b, c, d, e] = [-2, -1, 0, 1, 2].map(|j| src.row_clamped(y + j));
    let taps = a.iter().zip(b).zip(c).zip(d).zip(e);
    let sums = taps.map(|((((a, b), c), d), e)| (b + d, a + e, d - b, e - a, *c));
    match rows {
        [l, e5] => {
            for ((l, e5), (p1, p2, m1, m2, c)) in l.iter_mut().zip(e5.iter_mut()).zip(sums) {
                *l = p2 + 4.0 * p1 + 6.0 * c;
                *e5 = m2 + 2.0 * m1;
            }
        }
        [l, e5, s] => {
            let out = l.iter_mut().zip(e5.iter_mut()).zip(s.iter_mut());
            for (((l, e5), s), (p1, p2, m1, m2, c)) in out.zip(sums) {
                *l = p2 + 4.0 * p1 + 6.0 * c;
                *e5 = m2 + 2.0 * m1;
                *s = 2.0 * c - p2;
            }
        }
        [l, e5, s, r] => {
            let out = l
                .iter_mut()
                .zip(e5.iter_mut())
                .zip(s.iter_mut())
                .zip(r.iter_mut());
            for ((((l, e5), s), r), (p1, p2, m1, m2, c)) in out.zip(sums) {
                *l = p2 + 4.0 * p1 + 6.0 * c;
                *e5 = m2 + 2.0 * m1;
                *s = 2.0 * c - p2;
                *r = p2 - 4.0 * p1 + 6.0 * c;
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn energies(f: impl Fn(usize, usize) -> f32) -> [[f32; LAWS_FEATURES]; GRID_ROWS * GRID_COLS] {
        let mut y = Plane::default();
        y.resize(320, 240);
        for yy in 0..240 {
            for x in 0..320 {
                y.data[yy * 320 + x] = f(x, yy);
            }
        }
        let mut out = [[0.0; LAWS_FEATURES]; GRID_ROWS * GRID_COLS];
        Laws::default().compute(&y, &WindowGrid::new(320, 240), &mut out);
        out
    }

    #[test]
    fn a_flat_image_has_no_texture_energy() {
        let out = energies(|_, _| 0.6);
        assert!(out.iter().flatten().all(|v| v.abs() < 1e-5), "{out:?}");
    }

    #[test]
    fn vertical_stripes_excite_the_horizontal_edge_mask_only_where_they_are() {
        // Stripes of period 8 in the left half of the image, flat elsewhere.
        let out = energies(|x, _| {
            if x < 160 {
                (x as f32 * std::f32::consts::TAU / 8.0).sin() * 0.5 + 0.5
            } else {
                0.5
            }
        });
        let (left, right) = (&out[GRID_COLS + 1], &out[GRID_COLS + 6]);
        assert!(left[0] > 1.0, "L5E5 on stripes: {left:?}");
        assert!(right.iter().all(|v| v.abs() < 1e-5), "flat half: {right:?}");
        // Nothing varies vertically, so masks with a zero-sum vertical vector stay silent.
        for m in 3..LAWS_FEATURES {
            assert!(
                left[m] < 1e-4,
                "{} on vertical stripes: {left:?}",
                LAWS_MASKS[m]
            );
        }
    }
}
